"""The study: groups (densities or a custom .sumocfg) x seeds x controllers, in parallel processes.

Each run writes into OUT/runs/<group>/<controller>/seed<N>/ and is skipped when its run.json
(written last) exists, so an interrupted study resumes. Runs of controller `cloud` each open
their own cloud (vehicle ids repeat across runs). The report (summary.json, report.md, figures)
and the combined per-CV records (cv_records.csv) go to OUT.
"""

from __future__ import annotations

import csv
import json
from collections.abc import Mapping, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from dataclasses import dataclass, field, replace
from multiprocessing import get_context
from pathlib import Path
from typing import Any, Literal

from .report import find_runs, write_report
from .sumo.driver import run
from .sumo.maps import DEFAULT_RANGE_M
from .sumo.runconfig import Controller, Pacing, RunConfig, SessionFactory
from .sumo.scenario import Scenario, builtin_sumocfg
from .termination import stop_workers, terminate_as_interrupt

REPO_ROOT = Path(__file__).resolve().parents[2]
DEFAULT_TEMPLATE = REPO_ROOT / "template.yaml"


@dataclass(frozen=True)
class CloudOptions:
    transport: str = "local"
    stack_name: str = "cvadvisory"
    region: str = "us-east-1"
    template: Path = DEFAULT_TEMPLATE
    parameters: Mapping[str, str] = field(default_factory=dict)
    signal_parameters: Mapping[str, str] = field(default_factory=dict)  # signal.yaml's
    endpoint: str | None = None  # local: a running `cvadvisory local up` to attach to

    @property
    def shared(self) -> bool:
        """The cloud outlives the run (a deployed stack or an attached local cloud)."""
        return self.transport == "aws" or (self.transport == "local" and bool(self.endpoint))


def session_factory(opts: CloudOptions, workdir: Path) -> SessionFactory:
    """Opens the cloud of one run (imported lazily: the transports are another helper's)."""

    def factory(signal_ids: Sequence[str]) -> Any:
        from .cloud.transports import open_cloud
        from .cloud.usage import recording

        cloud = open_cloud(
            opts.transport,  # type: ignore[arg-type]
            signal_ids=signal_ids,
            template=opts.template,
            parameters=dict(opts.parameters),
            signal_parameters=dict(opts.signal_parameters),
            stack_name=opts.stack_name,
            region=opts.region,
            workdir=workdir,
            endpoint=opts.endpoint,
        )
        # what the run used, for ``cvadvisory cost --from-run`` (cloud/usage.py)
        return recording(cloud, workdir, len(signal_ids))

    return factory


@dataclass(frozen=True)
class Job:
    group: str
    sumocfg: Path
    controller: Controller
    seed: int
    out: Path
    cv_types: frozenset[str] | None
    pacing: Pacing
    penetration: float
    compliance: float
    apply: Literal["slowdown", "setspeed"]
    step_length_s: float
    cloud: CloudOptions
    scenario_name: str
    begin_s: float | None = None
    end_s: float | None = None
    measure_until_s: float | None = None
    map_range_m: float = DEFAULT_RANGE_M


def run_dir(out: Path, group: str, controller: str, seed: int) -> Path:
    return out / "runs" / group / controller / f"seed{seed}"


def run_job(job: Job, progress: bool = False) -> dict[str, Any]:
    """One run (in a worker process); returns its run.json content."""
    sc = Scenario.from_sumocfg(job.sumocfg, name=job.scenario_name)
    cfg = RunConfig(
        scenario=sc,
        controller=job.controller,
        seed=job.seed,
        out=job.out,
        group=job.group,
        cv_types=job.cv_types,
        step_length_s=job.step_length_s,
        pacing=job.pacing,
        penetration=job.penetration,
        compliance=job.compliance,
        apply=job.apply,
        begin_s=job.begin_s,
        end_s=job.end_s,
        measure_until_s=job.measure_until_s,
        map_range_m=job.map_range_m,
        progress=progress,
        transport=job.cloud.transport,
    )
    factory = session_factory(job.cloud, job.out / "cloud") if job.controller == "cloud" else None
    return run(cfg, factory).meta


def group_configs(
    densities: Sequence[str], sumocfg: Path | None, scenario: str = "corridor"
) -> list[tuple[str, Path]]:
    """(group, .sumocfg) per group; built-in nets are built here, before the workers start."""
    if sumocfg is not None:
        Scenario.from_sumocfg(sumocfg)
        return [("custom", sumocfg)]
    return [(d, builtin_sumocfg(scenario, d)) for d in densities]


def plan_jobs(
    out: Path,
    groups: Sequence[tuple[str, Path]],
    seeds: Sequence[int],
    controllers: Sequence[Controller],
    template: Job,
) -> list[Job]:
    jobs = []
    for seed in seeds:
        for group, cfg in groups:
            for c in controllers:
                jobs.append(
                    replace(
                        template,
                        group=group,
                        sumocfg=cfg,
                        controller=c,
                        seed=seed,
                        out=run_dir(out, group, c, seed),
                    )
                )
    return jobs


def run_study(jobs: Sequence[Job], out: Path, n_jobs: int, progress: bool = True) -> str:
    """Run the missing jobs with `n_jobs` processes, then write the report; returns markdown."""
    todo = [j for j in jobs if not (j.out / "run.json").exists()]
    from tqdm import tqdm

    # One fresh process per run, even with one job: libsumo is process-global state and keeps
    # some of it from one run to the next, so a run reused in a process would depend on the
    # runs before it there (on the scheduling, or on where a study resumed).
    with (
        tqdm(
            total=len(jobs), initial=len(jobs) - len(todo), unit="run", disable=not progress
        ) as bar,
        ProcessPoolExecutor(
            max_workers=max(1, n_jobs),
            mp_context=get_context("spawn"),
            initializer=terminate_as_interrupt,
            max_tasks_per_child=1,
        ) as pool,
    ):
        pending: set[Future[dict[str, Any]]] = {pool.submit(run_job, j) for j in todo}
        try:
            while pending:
                done, pending = wait(pending, return_when=FIRST_COMPLETED)
                for f in done:
                    f.result()
                    bar.update(1)
        except BaseException:
            stop_workers(pool)
            raise
    runs = [r for r in find_runs(out / "runs") if r.meta.get("controller")]
    wanted = {str(j.out.resolve()) for j in jobs}
    runs = [r for r in runs if str(Path(r.meta["config"]["out"]).resolve()) in wanted]
    _combined_records(jobs, out)
    return write_report(runs, out)


def _combined_records(jobs: Sequence[Job], out: Path) -> None:
    rows: list[dict[str, Any]] = []
    for j in jobs:
        path = j.out / "cv.csv"
        if not path.exists():
            continue
        with path.open(newline="") as fh:
            for row in csv.DictReader(fh):
                rows.append({"group": j.group, "controller": j.controller, "seed": j.seed, **row})
    if not rows:
        return
    with (out / "cv_records.csv").open("w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)


def write_study_meta(out: Path, meta: Mapping[str, Any]) -> None:
    out.mkdir(parents=True, exist_ok=True)
    (out / "study.json").write_text(json.dumps(dict(meta), indent=2, default=str))
