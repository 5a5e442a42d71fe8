"""Console script `cvadvisory` (names are a contract; see docs/STUDY.md).

cvadvisory simulate --controller none|none-obey|sumo-glosa|cloud --transport inproc|local|aws
                    [--sumocfg FILE | [--scenario corridor|arterial|grid|actuated] --density D]
                    --seed N --out DIR
cvadvisory experiment [--sumocfg FILE | [--scenario S] --densities low,medium,high] --seeds N
                    --controllers none,sumo-glosa,cloud --transport ... --jobs J --out DIR
cvadvisory map [--sumocfg FILE | --scenario S] [--out DIR] [--range M]
cvadvisory local up ...      -> cvadvisory.cloud.localup.up_main
cvadvisory local env-vars    -> cvadvisory.cloud.envvars.main
cvadvisory signals deploy|list --stack-name S (--sumocfg F | --signals a,b)
                             -> cvadvisory.cloud.signals.main
cvadvisory bench core ...    -> cvadvisory.bench_core.main
cvadvisory bench cloud ...   -> cvadvisory.cloud.bench.main
cvadvisory bench scale ...   -> cvadvisory.cloud.bench_scale.main
cvadvisory cost ...          -> cvadvisory.cost.cli.main

A failure a user can act on is one line on stderr and a non-zero exit; ``--debug`` (anywhere on
the command line) or CVADVISORY_DEBUG=1 shows the traceback instead.
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys
import time
from pathlib import Path
from typing import cast

from .errors import failure_code, failure_line
from .sumo.maps import DEFAULT_RANGE_M
from .sumo.runconfig import CONTROLLERS, Controller, Pacing
from .sumo.scenario import BUILTIN_SCENARIOS, DENSITIES
from .termination import TERMINATED_EXIT, Terminated, sigterm_interrupts

TRANSPORTS = ("inproc", "local", "aws")


def _csv(value: str) -> list[str]:
    return [v.strip() for v in value.split(",") if v.strip()]


def _common(p: argparse.ArgumentParser) -> None:
    src = p.add_mutually_exclusive_group()
    src.add_argument("--sumocfg", type=Path, help="any SUMO scenario (group 'custom')")
    src.add_argument(
        "--scenario",
        choices=BUILTIN_SCENARIOS,
        default="corridor",
        help="built-in scenario, one .sumocfg per density (docs/STUDY.md)",
    )
    p.add_argument("--transport", choices=TRANSPORTS, default="local")
    p.add_argument(
        "--endpoint",
        default=None,
        metavar="URL",
        help="local: attach to the running `cvadvisory local up` at URL (the moto endpoint it "
        "printed) instead of starting a cloud; default: $AWS_ENDPOINT_URL_CLOUDFORMATION if set",
    )
    p.add_argument("--stack-name", default="cvadvisory", help="aws: the deployed stack")
    p.add_argument("--region", default="us-east-1", help="aws: the stack's region")
    p.add_argument("--template", type=Path, default=None, help="SAM template (default: repo's)")
    p.add_argument(
        "--parameter", action="append", default=[], metavar="KEY=VALUE", help="template parameter"
    )
    p.add_argument(
        "--signal-parameter",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="signal.yaml parameter of every signal stack (inproc/local): EnhancedFanOut=false",
    )
    p.add_argument(
        "--cv-types",
        type=_csv,
        default=None,
        help="vTypes or vTypeDistributions that are CVs (default: 'cv' on the built-in "
        "scenarios, every motor vehicle on --sumocfg: no bicycles, trams, ...)",
    )
    p.add_argument("--pacing", choices=("lockstep", "realtime"), default="lockstep")
    p.add_argument("--penetration", type=float, default=1.0, help="share of CVs connected")
    p.add_argument("--compliance", type=float, default=1.0, help="P(a CV follows advisories)")
    p.add_argument(
        "--apply",
        choices=["slowdown", "setspeed"],
        default="slowdown",
        help="how a CV follows an advisory: ramp over its horizon (slowDown) or jump (setSpeed)",
    )
    p.add_argument("--step-length", type=float, default=0.2, help="SUMO step (s)")
    p.add_argument("--begin", type=float, default=None, help="SUMO begin (s; default: config's)")
    p.add_argument(
        "--map-range",
        type=float,
        default=DEFAULT_RANGE_M,
        help="advisory range: how far upstream MAP lanes reach (m)",
    )
    p.add_argument(
        "--end",
        type=float,
        default=None,
        help="SUMO end (s; default: config's, else until the network is empty)",
    )
    p.add_argument(
        "--measure-until",
        type=float,
        default=None,
        metavar="T",
        help="measure the CVs departing before T (s) only, and run on until they have all "
        "arrived (default: every CV departing before the end)",
    )
    p.add_argument("--out", type=Path, required=True)
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    return None


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="cvadvisory", description=__doc__.split("\n\n")[0])
    parser.add_argument("--debug", action="store_true", help="tracebacks instead of one line")
    sub = parser.add_subparsers(dest="command", required=True)

    sim = sub.add_parser("simulate", help="one run")
    _common(sim)
    sim.add_argument("--density", choices=DENSITIES, default="medium")
    sim.add_argument("--controller", choices=CONTROLLERS, default="none")
    sim.add_argument("--seed", type=int, default=1)
    sim.add_argument("--gui", action="store_true", help="traci + sumo-gui")

    exp = sub.add_parser("experiment", help="the study: groups x seeds x controllers")
    _common(exp)
    exp.add_argument("--densities", type=_csv, default=list(DENSITIES))
    exp.add_argument("--seeds", type=int, default=10, help="seeds 1..N")
    exp.add_argument("--controllers", type=_csv, default=list(CONTROLLERS))
    exp.add_argument("--jobs", type=int, default=2, help="parallel processes")

    mp = sub.add_parser("map", help="the MAPs of a scenario: per-signal summary and a plot")
    src = mp.add_mutually_exclusive_group()
    src.add_argument("--sumocfg", type=Path, help="any SUMO scenario")
    src.add_argument("--scenario", choices=BUILTIN_SCENARIOS, default="corridor")
    mp.add_argument("--density", choices=DENSITIES, default="medium")
    mp.add_argument("--range", type=float, default=DEFAULT_RANGE_M, help="advisory range (m)")
    mp.add_argument("--out", type=Path, default=None, help="default: out/map/<scenario>")

    local = sub.add_parser("local", help="the embedded local cloud")
    local.add_argument("action", choices=("up", "env-vars"))
    signals = sub.add_parser("signals", help="deploy/list the signal stacks of an AWS stack")
    signals.add_argument("action", choices=("deploy", "list"))
    bench = sub.add_parser("bench", help="benchmarks")
    bench.add_argument("target", choices=("core", "cloud", "scale"))
    sub.add_parser("cost", help="monthly cost per intersection from measured usage")
    return parser


_DELEGATES = {
    ("local", "up"): ("cvadvisory.cloud.localup", "up_main"),
    ("local", "env-vars"): ("cvadvisory.cloud.envvars", "main"),
    ("signals", "deploy"): ("cvadvisory.cloud.signals", "main"),
    ("signals", "list"): ("cvadvisory.cloud.signals", "main"),
    ("bench", "core"): ("cvadvisory.bench_core", "main"),
    ("bench", "cloud"): ("cvadvisory.cloud.bench", "main"),
    ("bench", "scale"): ("cvadvisory.cloud.bench_scale", "main"),
}


def _delegate(argv: list[str]) -> int | None:
    if argv[:1] == ["cost"]:  # one command, its own options
        from .cost.cli import main as cost_main

        return int(cost_main(argv[1:]))
    if len(argv) >= 2 and (argv[0], argv[1]) in _DELEGATES:
        module, func = _DELEGATES[(argv[0], argv[1])]
        try:
            fn = getattr(importlib.import_module(module), func)
        except (ImportError, AttributeError) as exc:
            print(
                f"cvadvisory {argv[0]} {argv[1]}: {module}.{func} unavailable ({exc})",
                file=sys.stderr,
            )
            return 2
        return int(fn(argv[1:] if argv[0] == "signals" else argv[2:]))
    return None


def main(argv: list[str] | None = None) -> int:
    args_list = list(sys.argv[1:] if argv is None else argv)
    debug = "--debug" in args_list or os.environ.get("CVADVISORY_DEBUG") == "1"
    args_list = [a for a in args_list if a != "--debug"]
    words = [a for a in args_list[:2] if not a.startswith("-")]
    try:
        with sigterm_interrupts():
            return _main(args_list)
    except Terminated:
        print("terminated", file=sys.stderr)
        return TERMINATED_EXIT
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    except Exception as err:
        if debug:
            raise
        print(f"cvadvisory {' '.join(words)}: {failure_line(err, args_list)}", file=sys.stderr)
        return failure_code(err)


def _main(args_list: list[str]) -> int:
    delegated = _delegate(args_list)
    if delegated is not None:
        return delegated
    args = build_parser().parse_args(args_list)
    if args.command == "simulate":
        return _simulate(args)
    if args.command == "experiment":
        return _experiment(args)
    if args.command == "map":
        return _map(args)
    build_parser().print_help()
    return 2


def _cloud_opts(args: argparse.Namespace) -> object:
    from .experiment import DEFAULT_TEMPLATE, CloudOptions

    params = dict(kv.split("=", 1) for kv in args.parameter)
    endpoint = args.endpoint
    if args.transport == "local" and endpoint is None:
        endpoint = os.environ.get("AWS_ENDPOINT_URL_CLOUDFORMATION") or None
        if endpoint:
            print(
                f"attaching to the local cloud at {endpoint} (AWS_ENDPOINT_URL_CLOUDFORMATION)",
                file=sys.stderr,
            )
    return CloudOptions(
        transport=args.transport,
        stack_name=args.stack_name,
        region=args.region,
        template=args.template or DEFAULT_TEMPLATE,
        parameters=params,
        signal_parameters=dict(kv.split("=", 1) for kv in args.signal_parameter),
        endpoint=endpoint if args.transport == "local" else None,
    )


def _preflight(opts: object, sumocfgs: list[Path]) -> None:
    """A cloud the run does not start (aws, or an attached local one) must serve every signal
    of the scenario: checked once, before any SUMO starts (one line otherwise)."""
    from .cloud.transports import open_cloud
    from .experiment import CloudOptions
    from .sumo.scenario import Scenario
    from .sumo.signal_ids import scenario_signal_ids

    o = cast(CloudOptions, opts)
    if not o.shared:
        return
    ids: list[str] = []
    for cfg in sumocfgs:
        ids += scenario_signal_ids(Scenario.from_sumocfg(cfg))
    cloud = open_cloud(
        o.transport,  # type: ignore[arg-type]
        signal_ids=list(dict.fromkeys(ids)),
        stack_name=o.stack_name,
        region=o.region,
        endpoint=o.endpoint,
    )
    with cloud:
        pass  # opening it checked the stack, every signal's stream and controller role


def _cv_types(args: argparse.Namespace) -> frozenset[str] | None:
    if args.cv_types is not None:
        return frozenset(args.cv_types)
    return None if args.sumocfg is not None else frozenset({"cv"})


def _simulate(args: argparse.Namespace) -> int:
    from .experiment import CloudOptions, session_factory
    from .report import load_run, write_report
    from .sumo.driver import run
    from .sumo.runconfig import RunConfig
    from .sumo.scenario import Scenario, builtin_sumocfg

    if args.sumocfg is not None:
        sc, group = Scenario.from_sumocfg(args.sumocfg), "custom"
    else:
        sc, group = (
            Scenario.from_sumocfg(builtin_sumocfg(args.scenario, args.density), name=args.scenario),
            args.density,
        )
    opts = cast(CloudOptions, _cloud_opts(args))
    if args.controller == "cloud":
        _preflight(opts, [sc.sumocfg] if sc.sumocfg else [])
    cfg = RunConfig(
        scenario=sc,
        controller=cast(Controller, args.controller),
        seed=args.seed,
        out=args.out,
        group=group,
        cv_types=_cv_types(args),
        step_length_s=args.step_length,
        pacing=cast(Pacing, args.pacing),
        penetration=args.penetration,
        compliance=args.compliance,
        apply=args.apply,
        begin_s=args.begin,
        end_s=args.end,
        measure_until_s=args.measure_until,
        map_range_m=args.map_range,
        gui=args.gui,
        progress=not args.quiet,
        transport=args.transport,
    )
    factory = session_factory(opts, args.out / "cloud") if args.controller == "cloud" else None
    res = run(cfg, factory)
    text = write_report([load_run(args.out)], args.out)
    print(text)
    print(
        f"{args.controller} {group} seed {args.seed}: {res.finished}/{res.cvs} CVs finished, "
        f"sim {res.sim_s:.0f} s in {res.wall_s:.1f} s wall, {res.ticks} ticks, "
        f"{res.advisories_applied} advisories applied -> {args.out}"
    )
    return 0


def _map(args: argparse.Namespace) -> int:
    from .sumo.mapview import write_map_outputs
    from .sumo.scenario import Scenario, builtin_sumocfg

    if args.sumocfg is not None:
        sc = Scenario.from_sumocfg(args.sumocfg)
    else:
        sc = Scenario.from_sumocfg(builtin_sumocfg(args.scenario, args.density), args.scenario)
    out = args.out or Path("out") / "map" / sc.name
    text, files = write_map_outputs(sc, out, args.range)
    print(text)
    print("wrote " + ", ".join(str(f) for f in files))
    return 0


def _experiment(args: argparse.Namespace) -> int:
    from .experiment import CloudOptions, Job, group_configs, plan_jobs, run_study, write_study_meta

    bad = [c for c in args.controllers if c not in CONTROLLERS]
    bad += [d for d in args.densities if d not in DENSITIES]
    if bad:
        print(f"unknown controllers/densities: {bad}", file=sys.stderr)
        return 2
    opts = cast(CloudOptions, _cloud_opts(args))
    groups = group_configs(args.densities, args.sumocfg, args.scenario)
    n_jobs = args.jobs
    if "cloud" in args.controllers:
        _preflight(opts, [cfg for _, cfg in groups])
        if opts.shared and n_jobs > 1:
            # Runs on one cloud share its signals and vehicle ids: they must not overlap.
            print(f"runs share the {opts.transport} cloud: --jobs 1", file=sys.stderr)
            n_jobs = 1
    template = Job(
        group="",
        sumocfg=groups[0][1],
        controller="none",
        seed=0,
        out=args.out,
        cv_types=_cv_types(args),
        pacing=cast(Pacing, args.pacing),
        penetration=args.penetration,
        compliance=args.compliance,
        apply=args.apply,
        step_length_s=args.step_length,
        begin_s=args.begin,
        end_s=args.end,
        measure_until_s=args.measure_until,
        map_range_m=args.map_range,
        cloud=opts,
        scenario_name=args.scenario if args.sumocfg is None else args.sumocfg.stem,
    )
    seeds = list(range(1, args.seeds + 1))
    controllers = [cast(Controller, c) for c in args.controllers]
    jobs = plan_jobs(args.out, groups, seeds, controllers, template)
    write_study_meta(args.out, {"argv": sys.argv, "jobs": len(jobs), "seeds": seeds})
    t = time.perf_counter()
    text = run_study(jobs, args.out, n_jobs, progress=not args.quiet)
    print(text)
    print(f"{len(jobs)} runs in {time.perf_counter() - t:.1f} s -> {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
