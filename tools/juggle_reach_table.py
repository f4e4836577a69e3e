"""The juggler's reach bound over flight time, capture radius and mechanism travel.

    python tools/juggle_reach_table.py [--flights 4800] [--seed 0] [--out reports/juggle/reach_bound.md]

Writes ``reports/juggle/reach_bound.md`` and ``reach_bound.json`` beside it: for each flight
time T (with the throw interval that keeps one ball in the air), capture radius and
mechanism, the share of flights :func:`eyehand.juggle.reach.reach_bound` finds no
controller could catch in gusty 0.5 m/s wind, and the expected count per 600 s.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from dataclasses import replace
from pathlib import Path

from eyehand.juggle.config import JugglerConfig
from eyehand.juggle.reach import REASONS, reach_bound
from eyehand.juggle.sim import SimConfig
from eyehand.juggle.wind import WindConfig

ROOT = Path(__file__).resolve().parents[1]
PATTERNS = ((0.86, 0.57), (0.75, 0.50), (0.65, 0.43))  # (flight time T, throw interval h), s
CAPTURES_MM = (20, 30, 50)
MECHANISMS = {"report": (30.0, 10.0), "wide": (45.0, 25.0)}  # tilt, pan travel ±, degrees
CATCH_TILT_DEG = -12.0
WIND_SPEED = 0.5


def wilson(k: int, n: int, z: float = 1.96) -> tuple[float, float]:
    """95 % Wilson score interval of a binomial proportion k / n (sound at k = 0)."""
    p = k / n
    c = (p + z * z / (2 * n)) / (1 + z * z / n)
    w = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return max(0.0, c - w), min(1.0, c + w)


def rows(flights: int, seed: int, progress):
    cfg0 = JugglerConfig()
    wind = WindConfig("gusty", speed=WIND_SPEED)
    blocks = [(T, h, False) for T, h in PATTERNS] + [(PATTERNS[0][0], PATTERNS[0][1], True)]
    for T, h, forecast in blocks:
        sim = SimConfig(wind=wind, flight_time=T, throw_interval=h, catch_tilt_deg=CATCH_TILT_DEG)
        for mech, (tilt, pan) in MECHANISMS.items():
            cfg = replace(cfg0, tilt=replace(cfg0.tilt, travel=math.radians(tilt)),
                          pan=replace(cfg0.pan, travel=math.radians(pan)))
            for cap in CAPTURES_MM:
                t0 = time.perf_counter()
                rb = reach_bound(sim, cfg, flights=flights, seed=seed, capture=cap / 1000, gust_forecast=forecast)
                lo, hi = wilson(rb.unreachable, rb.flights)
                row = {"flight_time_s": T, "throw_interval_s": h, "mechanism": mech, "tilt_travel_deg": tilt,
                       "pan_travel_deg": pan, "gust_forecast": forecast, "capture_mm": cap,
                       "per_600s_ci95": [lo * 600 / h, hi * 600 / h], "bound": rb.to_dict()}
                progress(f"T {T} {mech} forecast={forecast} capture {cap} mm: {rb.unreachable}/{rb.flights} "
                         f"({time.perf_counter() - t0:.1f} s)")
                yield row


def markdown(table: list[dict], flights: int, seed: int, wall: float) -> str:
    g = WindConfig()
    head = f"""# Reach bound: drops no controller could avoid in gusty wind

Regenerate: `python tools/juggle_reach_table.py --flights {flights} --seed {seed}` ({wall:.0f} s here).

What the bound assumes (`eyehand.juggle.reach.reach_bound`): the pattern's four throws (cups
A and B, both parallel ball planes at ±7.5°), catch tilt {CATCH_TILT_DEG:g}°, arm half-length
0.30 m, each launched by the planner's flight model for the *known* mean wind, exactly
(no launch noise, no learning offsets); the ball then flies (RK4, 2 ms) in the mean wind
{WIND_SPEED} m/s (24 headings) plus an Ornstein–Uhlenbeck gust per horizontal axis (σ {g.gust_sigma} m/s,
τ {g.gust_tau:g} s, stationary at the release: the sim's `WindConfig` defaults). A flight counts as
unreachable when its centre, while descending, never passes within the capture radius of a
seat the catching cup can reach: the sphere of radius L, pan within the travel of the
cup's centre azimuth, tilt within ±travel. Nothing else is modelled: the arm is
infinitely fast, the catch point is known, the cups never touch, the other ball is not there.
So each figure is a lower bound on the drops of any controller with that mechanism.
"Gust forecast" launches each flight for its own expected wind (mean plus the gust at the
release decaying as e^(−t/τ)): the best any wind estimate could do. {flights} flights per
row, seed {seed}; the same seed flies the same flights in every row of a block, so rows
differ only by capture and travel. 95 % interval: Wilson, on the fraction.
Capture: the cup's opening radius is 50 mm and the ball's 20 mm, so a ball whose centre comes
down more than ~30 mm off the cup's axis meets the rim; 50 mm is the loosest reading.
Reasons: *beyond reach* = missed even with unlimited travel (the ball falls past farther
than the capture radius outside the cups' sphere: the arm is too short); *tilt travel* =
unlimited tilt would catch it; *pan travel* = the rest (it needs more pan, perhaps with more
tilt). The nominal seat at −12° lies 300 (1 − cos 12°) = 6.6 mm inside the sphere's
horizon radius: "beyond reach" is, roughly, a ball blown outward by more than the capture + 6.6 mm.

"""
    lines = ["| T s (h s) | forecast | mechanism (tilt/pan ±°) | capture mm | unreachable | % | per 600 s (95 % CI) | "
             + " | ".join(REASONS) + " |",
             "|---|---|---|---|---|---|---|" + "---|" * len(REASONS)]
    for r in table:
        b = r["bound"]
        lo, hi = r["per_600s_ci95"]
        lines.append(f"| {r['flight_time_s']:.2f} ({r['throw_interval_s']:.2f}) | {'on' if r['gust_forecast'] else 'off'} "
                     f"| {r['mechanism']} ({r['tilt_travel_deg']:g}/{r['pan_travel_deg']:g}) | {r['capture_mm']} "
                     f"| {b['unreachable']}/{b['flights']} | {100 * b['fraction']:.2f} "
                     f"| {b['per_600s']:.1f} ({lo:.1f}–{hi:.1f}) | "
                     + " | ".join(str(b["by_reason"][k]) for k in REASONS) + " |")
    return head + "\n".join(lines) + "\n"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--flights", type=int, default=4800)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", type=Path, default=ROOT / "reports" / "juggle" / "reach_bound.md")
    args = ap.parse_args(argv)
    if args.flights < 1:
        ap.error(f"--flights must be >= 1, got {args.flights}")
    t0 = time.perf_counter()
    table = list(rows(args.flights, args.seed, lambda msg: print(msg, file=sys.stderr)))
    wall = time.perf_counter() - t0
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(markdown(table, args.flights, args.seed, wall))
    args.out.with_suffix(".json").write_text(json.dumps({"schema_version": 1, "flights": args.flights,
                                                         "seed": args.seed, "rows": table}, indent=1))
    print(f"wrote {args.out} and {args.out.with_suffix('.json')}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
