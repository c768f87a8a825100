"""The ``vehsim`` command line: a thin layer over the Python API.

    vehsim run SCENARIO [--out DIR] [--seed N] [--duration S] [--set key.path=value ...] [--quiet]
               [--ecu inprocess|udp|udp://127.0.0.1:PORT] [--realtime] [--reply-timeout S]
               [--hello-timeout S]
    vehsim ecu-serve SCENARIO [--set key.path=value ...] [--port N] [--once]
    vehsim list
    vehsim info VEHICLE [--json] | vehsim info --plugin NAME [--json]
    vehsim tyre eval TIR --inputs IN.csv --out OUT.csv [--mode 111]
    vehsim tyre plot TIR --out DIR
    vehsim tyre fit DATA --out FIT.tir [--start START.tir] [--seed N] [--groups fx,fy,gxa,gyk]
                    [--generations N] [--population N] [--report DIR] [--quiet]
    vehsim bench [--json] [--scenario S] [--duration S] [--ecu-scenario S] [--no-ecu]
    vehsim validate [--out DIR] [--quick]
    vehsim sweep SCENARIO --grid key.path=v1,v2 [--grid ...] [--set key.path=value ...] [--jobs N]
                 [--backend local|ray] [--ray-address ADDR] [--out DIR] [--quiet]
    vehsim sweep SCENARIO --sample key.path=uniform:LO:HI [--sample ...] --samples N --seed S [...]
    vehsim compare RUN_DIR... [--out DIR]
    vehsim search-speed SCENARIO --lo KPH --hi KPH [--tol KPH] [--out DIR] [--set ...] [--quiet]
    vehsim fmvss126 [--vehicle V] [--out DIR] [--directions both|left|right] [--sis-repeats N]
                    [--max-runs N] [--set ...] [--quiet]

Bad input exits with code 2 and a message naming the file and the field; a failed run
(divergence) exits with 1 after writing everything it recorded; SIGINT / SIGTERM end a run
as failed, write it, and exit with 130 / 143. ``fmvss126`` exits with 1
when a series fails (a run that rolls over or diverges is a failed run; the summary is
written all the same) and 0 when all runs passed, also for a series shortened by
``--max-runs``, which the summary reports as incomplete.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import tomllib
import warnings
from pathlib import Path

from vehsim.errors import ConfigError
from vehsim.interrupt import RunInterrupted
from vehsim.paths import SCENARIOS_DIR, resolve_scenario


def _value(text: str):
    """A --set value as TOML would read it (numbers, booleans, arrays, quoted strings), else a string."""
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text
    except RecursionError:
        raise ConfigError("--set", "value", text, "arrays and tables nested at most 32 levels") from None


def _parse_sets(items: list[str]) -> dict:
    out = {}
    for item in items:
        if "=" not in item:
            raise ConfigError("--set", item, item, "expected key.path=value")
        key, text = item.split("=", 1)
        out[key.strip()] = _value(text.strip())
    return out



def _print_mapping(values: dict, as_json: bool) -> None:
    if as_json:
        print(json.dumps(values, indent=2))
    else:
        width = max(map(len, values)) + 2
        for key, value in values.items():
            print(f"{key:{width}s} {value}")


def _overrides(args) -> dict:
    overrides = _parse_sets(args.set)
    if args.seed is not None:
        overrides["seed"] = args.seed
    if args.duration is not None:
        overrides["duration"] = args.duration
    return overrides


def _ecu_options(args):
    """The RemoteOptions of ``vehsim run --ecu ...`` (None in-process)."""
    if args.ecu == "inprocess":
        if args.realtime:
            raise ConfigError("vehsim run", "--realtime", True,
                              "real time needs the ECU over UDP: --ecu udp or --ecu udp://127.0.0.1:PORT")
        return None
    from vehsim.config import from_mapping
    from vehsim.ecu_remote import RemoteOptions, parse_endpoint

    parse_endpoint(args.ecu)
    given = {"reply_timeout": args.reply_timeout, "hello_timeout": args.hello_timeout,
             "realtime": True if args.realtime else None}
    return from_mapping(RemoteOptions, {k: v for k, v in given.items() if v is not None}, "vehsim run")


def cmd_run(args) -> int:
    import vehsim

    scenario = vehsim.load_scenario(resolve_scenario(args.scenario), _overrides(args))
    ecu_options = _ecu_options(args)
    out = Path(args.out) if args.out else Path("runs") / scenario.name
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)       # printed below, once, without a traceback line
        res = vehsim.run(scenario, out, progress=not args.quiet and sys.stderr.isatty(), ecu=args.ecu,
                         ecu_options=ecu_options)
    m = res.metrics
    for w in m.get("warnings", ()):
        print(f"vehsim: warning: {w}", file=sys.stderr)
    if not args.quiet:
        print(f"{scenario.name}: {res.status}"
              + (f" at t = {res.failure['time']:.3f} s: {res.failure['cause']}" if res.failure else ""))
        print(f"  simulated {m['simulated_time']['value']:.2f} s in {m['wall_time']['value']:.2f} s "
              f"(real-time factor {m['real_time_factor']['value']:.1f})")
        for key, v in m["metrics"].items():
            print(f"  {key:18s} {v['value']:12.4g} {v['unit']}")
        link = m.get("ecu_link")
        if link:
            rtt = link.get("rtt_us")
            print(f"  ecu link: {link['transport']} {link['mode']}, {link['commands']} commands: "
                  f"{link['applied']} applied, {link['lost']} lost, {link['late']} late, "
                  f"{link['overtaken']} overtaken"
                  + (f"; round trip mean {rtt['mean']:.0f} us, p99 {rtt['p99']:.0f} us" if rtt else ""))
        for kind, path in res.paths.items():
            print(f"  {kind:8s} {path}")
    return 0 if res.ok else 1


def cmd_ecu_serve(args) -> int:
    from vehsim.ecu_server import serve
    from vehsim.scenario import load_scenario, scenario_from_dict

    if args.resolved:       # the scenario exactly as the parent simulator resolved it
        data = json.loads(Path(args.resolved).read_text())
        scenario = scenario_from_dict(data["data"], data["source"])
    else:
        scenario = load_scenario(resolve_scenario(args.scenario), _overrides(args))
    return serve(scenario, args.port, once=args.once, parent=args.parent)


def cmd_list(args) -> int:
    from vehsim.paths import MODELS_DIR
    from vehsim.plugin_index import describe_all
    from vehsim.tyre.model_names import TYRE_MODEL_USE
    from vehsim.vehicle import list_vehicles

    print("vehicles: ", ", ".join(list_vehicles()))
    print("tyres:    ", ", ".join(sorted(p.stem for p in (MODELS_DIR / "tyres").glob("*.tir"))))
    print("roads:    ", ", ".join(sorted(p.stem for p in (MODELS_DIR / "roads").glob("*.toml"))))
    print("tyre models (tyre.model):")
    for name, use in TYRE_MODEL_USE.items():
        print(f"  {name:18s} {use}")
    print("scenarios:", ", ".join(sorted(p.stem for p in SCENARIOS_DIR.glob("*.toml"))))
    for kind, described in describe_all().items():
        print(f"{kind}s:")
        if not described:
            print("  (none)")
        for name, d in described.items():
            if "error" in d:
                print(f"  {name:16s} (cannot be described: {d['error']})")
                continue
            print(f"  {name:16s} {d['summary']} ({len(d['options'])} options)")
            if d.get("outputs"):
                outputs = ", ".join(f"{o['name']} [{o['unit']}]" for o in d["outputs"])
                print(f"  {'':16s} outputs: {outputs}")
    print("(vehsim info --plugin NAME: options, inputs, outputs and signals with units)")
    return 0


def _short(value) -> str:
    if isinstance(value, float):
        return f"{value:g}"
    text = str(value)
    return text if len(text) <= 24 else text[:21] + "..."


def _print_plugin(info: dict, as_json: bool) -> None:
    if as_json:
        print(json.dumps(info, indent=2, default=str))
        return
    print(f"{info['name']} ({info['kind']}, {info['class']})")
    print(f"  {info['summary']}")
    if info["kind"] == "controller":
        print(f"  takes {' | '.join(info['accepts'])} -> produces {info['produces']}")
    if info["options"]:
        print("  options:")
        for o in info["options"]:
            unit = f" {o['unit']}" if o["unit"] else ""
            allowed = f" {o['allowed']}" if o["allowed"] else ""
            print(f"    {o['name']:22s} = {_short(o['default']):>10s}{unit:10s}{allowed:18s} {o['doc']}")
    for title in ("inputs", "outputs", "signals"):
        if info.get(title):
            print(f"  {title}:")
            for s in info[title]:
                extra = " (per wheel: _fl _fr _rl _rr)" if s.get("per_wheel") else ""
                extra += " (optional)" if s.get("optional") else ""
                print(f"    {s['name']:22s} [{s['unit']}] {s['doc']}{extra}")


def cmd_info(args) -> int:
    if args.plugin:
        from vehsim.plugins import describe, kind_of

        kind = kind_of(args.plugin)
        if kind is None:
            raise ConfigError("vehsim info", "--plugin", args.plugin,
                              "not a registered plug-in (see vehsim list)")
        _print_plugin(describe(kind, args.plugin), args.json)
        return 0
    if not args.vehicle:
        raise ConfigError("vehsim info", "VEHICLE", None, "name a vehicle, or --plugin NAME")
    from vehsim.linear import vehicle_info
    from vehsim.paths import resolve_tyre
    from vehsim.tyre.magic_formula import MagicFormulaTyre
    from vehsim.vehicle import load_vehicle

    vehicle = load_vehicle(args.vehicle)
    tyre = MagicFormulaTyre.from_tir(resolve_tyre(args.tyre or vehicle.wheel.tyre, vehicle.source))
    _print_mapping(vehicle_info(vehicle, tyre), args.json)
    return 0


def cmd_tyre(args) -> int:
    from vehsim.tyre.curves import eval_csv, plot_curves
    from vehsim.tyre.magic_formula import MagicFormulaTyre

    if args.tyre_cmd == "eval":
        eval_csv(args.tir, args.inputs, args.out, use_mode=args.mode)
        print(f"wrote {args.out}")
    elif args.tyre_cmd == "fit":
        return _tyre_fit(args)
    else:
        for path in plot_curves(MagicFormulaTyre.from_tir(args.tir), args.out):
            print(f"wrote {path}")
    return 0


def _tyre_fit(args) -> int:
    from vehsim.config import from_mapping
    from vehsim.tyre.fit import FitOptions, fit_tyre

    given = {"seed": args.seed, "generations": args.generations, "population": args.population,
             "use_mode": args.mode, "progress": not args.quiet and sys.stderr.isatty()}
    if args.groups is not None:
        given["groups"] = [g.strip() for g in args.groups.split(",") if g.strip()]
    opts = from_mapping(FitOptions, {k: v for k, v in given.items() if v is not None}, "vehsim tyre fit")
    result, paths = fit_tyre(args.data, args.out, start=args.start, options=opts, report_dir=args.report)
    if not args.quiet:
        for g in result.groups:
            print(f"  {g.group.name:4s} {g.group.title:22s} {g.n_rows:5d} rows  RMS {g.rms:8.1f} N = "
                  f"{100 * g.rms / g.peak:5.2f} % of peak (start {100 * g.rms_start / g.peak:.2f} %)")
        print(f"wrote {paths['tir']}; report in {paths['json'].parent}")
    return 0


def cmd_bench(args) -> int:
    from vehsim.bench import bench, ecu_bench, recording_bench

    result = bench(resolve_scenario(args.scenario), duration=args.duration, steps=args.steps)
    if not args.no_ecu:
        result |= ecu_bench(resolve_scenario(args.ecu_scenario), duration=args.ecu_duration)
    result |= recording_bench()
    _print_mapping(result, args.json)
    return 0


def cmd_sweep(args) -> int:
    from vehsim.sampling import draw_points, parse_sample
    from vehsim.study import MAX_STUDY_RUNS, parse_grid, study_runs, sweep

    path = resolve_scenario(args.scenario)
    grid = parse_grid(args.grid or [], _value)
    if not grid and not args.sample:
        raise ConfigError("vehsim sweep", "--grid", None, "give at least one --grid or --sample")
    if args.samples is not None and not args.sample:
        raise ConfigError("vehsim sweep", "--samples", args.samples, "needs at least one --sample KEY=KIND:ARGS")
    samples = None
    if args.sample:
        samples = draw_points([parse_sample(s, _value) for s in args.sample],
                              100 if args.samples is None else args.samples, args.seed)
    rows = sweep(path, grid, Path(args.out or Path("runs") / f"sweep_{path.stem}"), jobs=args.jobs,
                 progress=not args.quiet and sys.stderr.isatty(), samples=samples, backend=args.backend,
                 ray_address=args.ray_address, fixed=_parse_sets(args.set))
    failed = [r for r in rows if r["status"] != "ok"]
    if not args.quiet:
        out = Path(rows[0]["run_dir"]).parent
        print(f"{len(rows)} runs, {len(failed)} failed; summary in {out}/summary.csv")
        recorded = len(study_runs(rows))
        if recorded == MAX_STUDY_RUNS and len(rows) > MAX_STUDY_RUNS:
            print(f"study.rrd: the first {MAX_STUDY_RUNS} runs (of {len(rows)}; every row is in summary.csv)")
    return 1 if failed else 0


def cmd_compare(args) -> int:
    from vehsim.study import compare

    md, paths = compare([Path(d) for d in args.runs], Path(args.out))
    print(md, end="")
    for p in paths:
        print(f"wrote {p}")
    return 0


def cmd_search_speed(args) -> int:
    from vehsim.manoeuvres.speed_search import search_entry_speed

    path = resolve_scenario(args.scenario)
    finite = all(math.isfinite(v) for v in (args.lo, args.hi, args.tol))
    if not (finite and 0 < args.lo < args.hi <= 400.0 and args.tol >= 0.01):
        raise ConfigError("vehsim search-speed", "--lo/--hi/--tol", f"{args.lo}/{args.hi}/{args.tol}",
                          "need 0 < lo < hi <= 400 km/h (the speed_kph range) and tol >= 0.01 km/h")
    out = Path(args.out or Path("runs") / f"search_{path.stem}")

    def progress(r):
        if not args.quiet:
            print(f"  {r.speed_kph:7.2f} km/h: {'pass' if r.passed else 'FAIL'} "
                  f"({r.cone_hits} cone hits, entry {r.entry_speed_kph:.1f} km/h)", flush=True)

    rep = search_entry_speed(path, args.lo, args.hi, args.tol, out, _parse_sets(args.set), progress)
    if not args.quiet:
        print(f"highest passing speed {rep.speed_kph:.2f} km/h (entry {rep.entry_speed_kph:.2f} "
              f"km/h); summary in {out}/summary.md")
    return 0 if rep.speed_kph == rep.speed_kph else 1     # NaN: even lo failed


def cmd_fmvss126(args) -> int:
    from vehsim.manoeuvres.fmvss126_runner import run_fmvss126

    directions = {"both": (1, -1), "left": (1,), "right": (-1,)}[args.directions]
    for option, value in (("--sis-repeats", args.sis_repeats), ("--max-runs", args.max_runs)):
        if value is not None and value < 1:
            raise ConfigError("vehsim fmvss126", option, value, "allowed >= 1 (a whole number)")
    out = Path(args.out or Path("runs") / "fmvss126")
    res = run_fmvss126(out, vehicle=args.vehicle, directions=directions,
                       sis_repeats=args.sis_repeats, max_runs=args.max_runs,
                       overrides=_parse_sets(args.set),
                       progress=None if args.quiet else lambda n: print(f"  {n}", flush=True))
    if not args.quiet:
        print((out / "summary.md").read_text(), end="")
    return 1 if res.verdict() == "FAIL" else 0       # "incomplete" (--max-runs) is no failure


def cmd_validate(args) -> int:
    from vehsim.validate import main as validate_main

    return validate_main(Path(args.out), quick=args.quick)


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="vehsim", description="MuJoCo 14-DOF vehicle simulator")
    sub = p.add_subparsers(dest="command", required=True)

    r = sub.add_parser("run", help="run a scenario, write timeseries.parquet, metrics.json, run.rrd")
    r.add_argument("scenario", help="scenario .toml, or a bundled scenario name")
    r.add_argument("--out", help="output directory (default runs/<scenario name>)")
    r.add_argument("--seed", type=int)
    r.add_argument("--duration", type=float, help="s")
    r.add_argument("--set", action="append", default=[], metavar="KEY.PATH=VALUE",
                   help="override a scenario field, e.g. initial.speed_kph=100 (repeatable)")
    r.add_argument("--quiet", action="store_true", help="no progress bar, no summary")
    r.add_argument("--ecu", default="inprocess", metavar="WHERE",
                   help="where the ECU stack runs: inprocess (default); udp: a child process over "
                        "UDP on 127.0.0.1; udp://127.0.0.1:PORT: a running `vehsim ecu-serve`")
    r.add_argument("--realtime", action="store_true",
                   help="over UDP: pace the plant to the wall clock; late commands are dropped "
                        "(default: the scenario's [ecu.link] mode, lockstep)")
    r.add_argument("--reply-timeout", type=float, metavar="S",
                   help="over UDP: s to wait for the ECU's reply (default: the stack's largest "
                        "call_timeout + 2 s)")
    r.add_argument("--hello-timeout", type=float, metavar="S",
                   help="over UDP: s for the ECU server to start and build its plug-ins (default 120)")
    r.set_defaults(func=cmd_run)

    e = sub.add_parser("ecu-serve", help="serve a scenario's ECU stack over UDP on 127.0.0.1 "
                                         "(controller in the loop)")
    e.add_argument("scenario", help="scenario .toml, or a bundled scenario name")
    e.add_argument("--set", action="append", default=[], metavar="KEY.PATH=VALUE",
                   help="override a scenario field, as for vehsim run (both sides must agree)")
    e.add_argument("--seed", type=int)
    e.add_argument("--duration", type=float, help="s")
    e.add_argument("--port", type=int, default=47800, help="UDP port (default 47800; 0: any free, printed)")
    e.add_argument("--once", action="store_true", help="exit after one session")
    e.add_argument("--resolved", help=argparse.SUPPRESS)   # the parent's resolved scenario (JSON)
    e.add_argument("--parent", type=int, help=argparse.SUPPRESS)   # exit when this process is gone
    e.set_defaults(func=cmd_ecu_serve)

    sub.add_parser("list", help="vehicles, tyres, roads, scenarios and plug-ins").set_defaults(func=cmd_list)

    i = sub.add_parser("info", help="vehicle data and linear handling figures, or a plug-in's "
                                    "options, inputs and outputs")
    i.add_argument("vehicle", nargs="?")
    i.add_argument("--plugin", help="a registered driver, estimator or controller (vehsim list)")
    i.add_argument("--tyre", help="tyre file instead of the vehicle's")
    i.add_argument("--json", action="store_true")
    i.set_defaults(func=cmd_info)

    t = sub.add_parser("tyre", help="evaluate, plot or fit a .tir tyre")
    tsub = t.add_subparsers(dest="tyre_cmd", required=True)
    te = tsub.add_parser("eval", help="MFeval-style evaluation of a CSV of inputs")
    te.add_argument("tir")
    te.add_argument("--inputs", required=True, help="CSV with columns Fz kappa alpha gamma phit Vx [P] (SI)")
    te.add_argument("--out", required=True)
    te.add_argument("--mode", type=int, default=111, help="MFeval useMode (default 111)")
    tp = tsub.add_parser("plot", help="force and moment curves (PNG)")
    tp.add_argument("tir")
    tp.add_argument("--out", required=True)
    tf = tsub.add_parser("fit", help="fit Magic Formula force parameters to measured forces (GA-RLS)")
    tf.add_argument("data", help="CSV with columns Fz kappa alpha gamma Vx Fx Fy [P] (SI; the output of "
                                 "vehsim tyre eval), or a run's timeseries.parquet")
    tf.add_argument("--out", required=True, help="fitted .tir")
    tf.add_argument("--start", help="start .tir or bundled tyre; its other parameters are copied "
                                    "(default ev_225_55R17, MF 6.1)")
    tf.add_argument("--seed", type=int, help="GA seed (default 0)")
    tf.add_argument("--groups", help="comma-separated subset of fx,fy,gxa,gyk (default all)")
    tf.add_argument("--generations", type=int, help="GA generations per group (default 60)")
    tf.add_argument("--population", type=int, help="GA population (default 40)")
    tf.add_argument("--mode", type=int, help="MFeval useMode of the data (default 111)")
    tf.add_argument("--report", help="report directory (default <out stem>_report next to --out)")
    tf.add_argument("--quiet", action="store_true")
    t.set_defaults(func=cmd_tyre)

    s = sub.add_parser("sweep", help="run a grid of scenario variants, with a summary table")
    s.add_argument("scenario")
    s.add_argument("--grid", action="append", metavar="KEY.PATH=V1,V2,...",
                   help="values of one field (repeatable: the grid is their product)")
    s.add_argument("--sample", action="append", metavar="KEY.PATH=KIND:ARGS",
                   help="a sampled field: uniform:LO:HI, normal:MEAN:SD, integer:LO:HI, choice:A,B,C (repeatable)")
    s.add_argument("--samples", type=int, help="Monte Carlo samples (default 100 with --sample)")
    s.add_argument("--seed", type=int, default=0, help="the samples' seed (default 0)")
    s.add_argument("--set", action="append", default=[], metavar="KEY.PATH=VALUE",
                   help="a fixed value for every point, e.g. output.rrd=false (repeatable; not a column)")
    s.add_argument("--jobs", type=int, default=1,
                   help="parallel processes (local), or concurrent tasks (ray); default 1")
    s.add_argument("--backend", default="local",
                   help="local (default: processes on this machine) or ray (Ray tasks; "
                        'pip install "vehsim[ray]")')
    s.add_argument("--ray-address", help="the Ray cluster, e.g. HEAD_IP:6379 or auto (default: "
                                         "$RAY_ADDRESS, else a local Ray with --jobs CPUs)")
    s.add_argument("--out", help="directory (default runs/sweep_<scenario>; with Ray on several "
                                 "nodes, on a filesystem they all mount)")
    s.add_argument("--quiet", action="store_true")
    s.set_defaults(func=cmd_sweep)

    c = sub.add_parser("compare", help="metrics table and overlay plots of run directories")
    c.add_argument("runs", nargs="+", help="run directories")
    c.add_argument("--out", default="runs/compare")
    c.set_defaults(func=cmd_compare)

    ss = sub.add_parser("search-speed", help="highest passing entry speed of a cone course "
                                             "(ISO 3888-2) by bisection")
    ss.add_argument("scenario", help="scenario with a [track] (e.g. iso3888_2)")
    ss.add_argument("--lo", type=float, required=True, help="lowest speed, km/h")
    ss.add_argument("--hi", type=float, required=True, help="highest speed, km/h")
    ss.add_argument("--tol", type=float, default=1.0, help="resolution, km/h (default 1)")
    ss.add_argument("--out", help="directory (default runs/search_<scenario>)")
    ss.add_argument("--set", action="append", default=[], metavar="KEY.PATH=VALUE")
    ss.add_argument("--quiet", action="store_true")
    ss.set_defaults(func=cmd_search_speed)

    f = sub.add_parser("fmvss126", help="FMVSS 126: slowly increasing steer -> A, then the "
                                        "sine-with-dwell series, with pass/fail")
    f.add_argument("--vehicle", help="vehicle (default: the scenarios' seed000_ev)")
    f.add_argument("--out", help="directory (default runs/fmvss126)")
    f.add_argument("--directions", choices=("both", "left", "right"), default="both",
                   help="the sine-with-dwell series to run (left = counterclockwise first "
                        "half-cycle); the SIS tests for A always run both ways (S7.6.1 "
                        "averages six tests: 3 left, 3 right)")
    f.add_argument("--sis-repeats", type=int, default=3,
                   help="SIS tests per direction, >= 1 (S7.6.1: 3, six in all)")
    f.add_argument("--max-runs", type=int,
                   help="only the first N (>= 1) runs of each series; the summary then says "
                        "the series is incomplete, not pass")
    f.add_argument("--set", action="append", default=[], metavar="KEY.PATH=VALUE",
                   help="override a field of both scenarios")
    f.add_argument("--quiet", action="store_true")
    f.set_defaults(func=cmd_fmvss126)

    v = sub.add_parser("validate", help="run the validation suite and write a report (Markdown, PNG)")
    v.add_argument("--out", default="runs/validation", help="report directory")
    v.add_argument("--quick", action="store_true", help="the shortened checks CI runs")
    v.set_defaults(func=cmd_validate)

    b = sub.add_parser("bench", help="cost of a plant step vs bare MuJoCo, and real-time factor")
    b.add_argument("--json", action="store_true")
    b.add_argument("--scenario", default="step_steer")
    b.add_argument("--duration", type=float, default=20.0, help="s of the whole-run measurement")
    b.add_argument("--steps", type=int, default=20000, help="steps per step-cost measurement")
    b.add_argument("--ecu-scenario", default="speed_estimation_braking",
                   help="scenario whose ECU stack is timed per plug-in (default speed_estimation_braking)")
    b.add_argument("--ecu-duration", type=float, help="s of the ECU run (default: the scenario's)")
    b.add_argument("--no-ecu", action="store_true", help="skip the ECU part")
    b.set_defaults(func=cmd_bench)
    return p


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except ConfigError as exc:
        print(f"vehsim: error: {exc}", file=sys.stderr)
        return 2
    except RunInterrupted as exc:     # outputs written; a second signal would not get here
        res = exc.result
        where = f" at t = {res.failure['time']:.3f} s" if res is not None and res.failure else ""
        paths = f"; outputs in {res.paths['metrics'].parent}" if res is not None and res.paths else ""
        print(f"vehsim: {exc}{where}{paths}", file=sys.stderr)
        return exc.exit_code
    except KeyboardInterrupt:         # before a run started (loading, compiling): nothing to keep
        print("vehsim: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
