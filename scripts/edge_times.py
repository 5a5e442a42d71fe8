"""Developer tool: where two runs differ, edge by edge (diagnosis of a travel-time loss).

Reads two SUMO vehroute outputs written with ``--vehroute-output.exit-times`` (``tune_direct.py
--vehroutes`` writes one per run as ``vehroutes.xml``) and, over the vehicles that depart before
``--depart-before`` in both, sums per edge the time spent there in run B minus run A:

    .venv/bin/python scripts/edge_times.py A/vehroutes.xml B/vehroutes.xml [--depart-before 900]

or over every seed and group of one scenario in a ``tune_direct.py --vehroutes`` output folder
(run pairs ``<scenario>_<group>_<seed>_<a>`` / ``..._<b>``), optionally only the vehicles whose
id starts with ``--vehicles``:

    .venv/bin/python scripts/edge_times.py --runs /tmp/cvadvisory-tune-XXXX --scenario corridor \
        [--a none --b cloud] [--vehicles cv_]
"""

from __future__ import annotations

import argparse
import sys
import xml.etree.ElementTree as ET
from collections import defaultdict
from pathlib import Path

EdgeTimes = dict[str, float]  # edge id -> s spent on it


def edge_times(path: Path, depart_before: float) -> dict[str, EdgeTimes]:
    """Vehicle id -> time per edge of its route (a vehicle driving an edge twice: summed).
    The dict keeps the route's order of first visits, so two runs' routes compare by keys."""
    out: dict[str, EdgeTimes] = {}
    for _, el in ET.iterparse(path):
        if el.tag != "vehicle":
            continue
        depart = float(el.get("depart", "nan"))
        route = el.find("route")
        exits = route.get("exitTimes") if route is not None else None
        if route is not None and exits and depart < depart_before:
            t = [depart, *map(float, exits.split())]
            times: EdgeTimes = defaultdict(float)
            for i, edge in enumerate(route.get("edges", "").split()):
                times[edge] += t[i + 1] - t[i]
            out[el.get("id", "")] = dict(times)
        el.clear()
    return out


def main(argv: list[str]) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("a", type=Path, nargs="?")
    ap.add_argument("b", type=Path, nargs="?")
    ap.add_argument("--runs", type=Path, help="a tune_direct.py --vehroutes output folder")
    ap.add_argument("--scenario", default="")
    ap.add_argument("--controller-a", dest="ca", default="none")
    ap.add_argument("--controller-b", dest="cb", default="cloud")
    ap.add_argument("--vehicles", default="", help="only vehicle ids with this prefix")
    ap.add_argument("--depart-before", type=float, default=float("inf"))
    ap.add_argument("--top", type=int, default=12)
    args = ap.parse_args(argv)
    if args.runs is not None:
        pairs = [
            (rb.with_name(rb.name.removesuffix(args.cb) + args.ca) / "vehroutes.xml",
             rb / "vehroutes.xml")
            for rb in sorted(args.runs.glob(f"{args.scenario}_*_*_{args.cb}"))
        ]  # fmt: skip
        pairs = [(pa, pb) for pa, pb in pairs if pa.exists() and pb.exists()]
    elif args.a is not None and args.b is not None:
        pairs = [(args.a, args.b)]
    else:
        ap.error("give two vehroutes files, or --runs and --scenario")
    per: dict[str, list[float]] = defaultdict(lambda: [0.0, 0.0, 0.0])  # n, B - A, A
    vehicles = rerouted = 0
    rerouted_s = 0.0
    for pa, pb in pairs:
        a, b = edge_times(pa, args.depart_before), edge_times(pb, args.depart_before)
        common = sorted(v for v in a.keys() & b.keys() if v.startswith(args.vehicles))
        vehicles += len(common)
        for vid in common:
            if list(a[vid]) != list(b[vid]):
                rerouted += 1
                rerouted_s += sum(b[vid].values()) - sum(a[vid].values())
            for edge, ta in a[vid].items():
                if edge in b[vid]:
                    row = per[edge]
                    row[0] += 1
                    row[1] += b[vid][edge] - ta
                    row[2] += ta
    total = sum(r[1] for r in per.values())
    each = total / max(1, vehicles)
    print(
        f"{len(pairs)} run pairs, {vehicles} vehicles in both; B - A = {total:.0f} s "
        f"({each:.2f} s each)"
    )
    if rerouted:
        # SUMO routes trips and from/to flows at insertion on the current travel times, so a
        # controller that changes traffic can change routes: such a loss is route choice's.
        print(f"{rerouted} vehicles took another route in B; their trip time B - A = "
              f"{rerouted_s:.0f} s")  # fmt: skip
    ranked = sorted(per.items(), key=lambda kv: -kv[1][1])
    for title, rows in (("losses", ranked[: args.top]), ("gains", ranked[::-1][: args.top])):
        print(f"{title}: edge, vehicles, B - A (s), per vehicle (s), A's mean time on it (s)")
        for edge, (n, d, ta) in rows:
            print(f"  {edge:>18} {n:5.0f} {d:9.0f} {d / n:7.1f} {ta / n:7.1f}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
