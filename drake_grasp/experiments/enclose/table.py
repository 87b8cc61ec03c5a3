"""The enclose table: every (object, preshape, profile) trial, its summary, and the
planning-time measurement (``docs/enclose.md`` §10–11)."""

from __future__ import annotations

import dataclasses as dc

import numpy as np

from drake_grasp.enclose.allegro_kinematics import allegro_finger
from drake_grasp.enclose.hand_plan import FINGER_SLICES, MASTER, PRESHAPE_TYPES, PROFILES, plan_enclose
from drake_grasp.errors import PlanningError
from drake_grasp.station import Scenario, make_station
from drake_grasp.experiments.enclose.params import OPEN_HAND
from drake_grasp.experiments.enclose.run import run_enclose
from drake_grasp.experiments.enclose.setups import enclose_setup


def run_table(objects=("cylinder", "bottle1", "box"), preshapes=PRESHAPE_TYPES, profiles=PROFILES, *,
              duration: float = 0.5, base: Scenario | None = None, keep_going: bool = False):
    """Every (object, preshape, profile) trial; one setup per (object, preshape).

    Returns ``(trials, setup failures)``; with ``keep_going`` a setup that fails is
    recorded and skipped instead of raised.
    """
    from drake_grasp.station import load_scenario
    from drake_grasp.station.kinematics import RobotKinematics

    kin = RobotKinematics()
    trials, failures = [], []
    base = base or load_scenario()
    for name in objects:
        scenario = dc.replace(base, object=dc.replace(base.object, name=name))
        station = make_station(scenario=scenario)
        for kind in preshapes:
            try:
                setup = enclose_setup(station, kin, kind)
            except PlanningError as exc:
                if not keep_going:
                    raise
                failures.append(f"{name}/{kind}: {str(exc)[:300]}")
                continue
            for profile in profiles:
                trials.append(run_enclose(scenario, preshape=kind, profile=profile, duration=duration,
                                          kin=kin, setup=setup))
    return trials, failures


def summarize(trials) -> list[dict]:
    """Per (object, preshape): momentum and impulse of each profile and their ratio to linear."""
    rows = {}
    for tr in trials:
        rows.setdefault((tr.object, tr.preshape), {})[tr.profile] = tr
    out = []
    for (obj, kind), by in rows.items():
        lin = by.get("linear")
        for profile, tr in by.items():
            ratio_m = ratio_i = None
            if lin and lin.momentum and tr.momentum is not None:
                ratio_m = tr.momentum / lin.momentum
            if lin and lin.impulse and tr.impulse is not None:
                ratio_i = tr.impulse / lin.impulse
            out.append(dict(object=obj, preshape=kind, profile=profile, touched=tr.touched,
                            momentum=tr.momentum, impulse=tr.impulse, momentum_ratio=ratio_m,
                            impulse_ratio=ratio_i, tip_speed=tr.tip_speed, t_contact=tr.t_contact,
                            tracking_error_max=tr.tracking_error_max, plan_status=tr.plan_status,
                            plan_time_ms_per_finger=tr.plan_time_ms / max(tr.plan_fingers, 1),
                            first_touch_time=tr.first_touch_time, first_touch_bodies=list(tr.first_touch_bodies),
                            object_displacement=tr.object_displacement,
                            master_remaining_path=tr.master_remaining_path, hand_drift=tr.hand_drift))
    return out


def format_table(rows) -> str:
    """The summary rows as a fixed-width text table (momentum in g m/s, impulse in mN s,
    lengths in mm): ratios to linear, contact time, the first-contact diagnostics and the
    tracking error."""
    head = (f"{'object':9} {'preshape':11} {'profile':13} {'p (g m/s)':>9} {'ratio':>6} {'J (mN s)':>9} {'ratio':>6} "
            f"{'t_c (s)':>7} {'first':>9} {'obj (mm)':>8} {'rem (mm)':>8} {'track (mrad)':>12}")
    lines = [head]

    def f(x, scale, fmt):
        if x is None:
            return fmt.replace("f", "s").replace(".3", "").replace(".2", "").replace(".1", "").format("-")
        return fmt.format(x * scale)

    for r in rows:
        first = ",".join(b.replace("link_", "l") for b in r.get("first_touch_bodies", ())) or "-"
        lines.append(f"{r['object']:9} {r['preshape']:11} {r['profile']:13} {f(r['momentum'], 1e3, '{:9.3f}')} "
                     f"{f(r['momentum_ratio'], 1, '{:6.2f}')} {f(r['impulse'], 1e3, '{:9.3f}')} "
                     f"{f(r['impulse_ratio'], 1, '{:6.2f}')} {f(r['t_contact'], 1, '{:7.3f}')} {first:>9} "
                     f"{f(r.get('object_displacement'), 1e3, '{:8.2f}')} {f(r.get('master_remaining_path'), 1e3, '{:8.2f}')} "
                     f"{1e3 * r['tracking_error_max']:12.1f}")
    return "\n".join(lines)


def planning_times(repeats: int = 20) -> dict:
    """Planning time per finger per plan (ms) for each preshape on a fixed Allegro problem
    (index contact ``q = (0, 0.85, 0.7, 0.6)`` from ``(0, 0.6, 0.5, 0.4)``, 43 mm, to 1 um).

    Each repeat calls :func:`~drake_grasp.enclose.hand_plan.plan_enclose` as a user does
    (default profile and samples) for every preshape in turn, so all see the same load.
    Medians of: ``{kind}_ms_per_finger`` the wall time of the knot plan (input checks,
    preshape, the master's iteration and every slave's IK at every knot: ``plan_time_s``);
    ``{kind}_cpu_ms_per_finger`` the same interval in this process's CPU time (without the
    time the scheduler gave other processes); ``{kind}_total_ms_per_finger`` the whole call,
    with the time parametrisation and the slaves' IK at every trajectory sample. Also the
    knots, the fallbacks and the final fingertip error of the plan, and the load average.

    Each call starts on a fresh scheduler slice (``os.sched_yield``): on a loaded machine a
    plan that straddles a slice boundary waits for other processes (a 2.5 ms plan measured
    3.4 ms median at load 13, 0.8 ms with the yield, its CPU time 0.82 ms). The yield is
    outside the timed interval; the CPU-time column shows what is left either way.
    """
    import os

    master = allegro_finger(MASTER)
    q0 = OPEN_HAND.copy()
    for name in ("index", "middle", "ring"):
        q0[FINGER_SLICES[name]] = [0.0, 0.6, 0.5, 0.4]
    q0[FINGER_SLICES["thumb"]] = [0.42, 1.07, 0.71, 1.56]
    contact = master.point(np.array([0.0, 0.85, 0.7, 0.6]))
    runs: dict = {kind: [] for kind in PRESHAPE_TYPES}
    plans = {}
    load = os.getloadavg()[0]
    for _ in range(repeats):
        for kind in PRESHAPE_TYPES:
            if hasattr(os, "sched_yield"):
                os.sched_yield()
            plan = plan_enclose(kind, q0, contact)
            n = len(plan.fingers)
            runs[kind].append((plan.plan_time_s / n, plan.plan_cpu_s / n, plan.total_time_s / n))
            plans[kind] = plan
    out: dict = {"repeats": repeats, "load_average": (load + os.getloadavg()[0]) / 2}
    for kind, rs in runs.items():
        wall, cpu, total = (1e3 * float(np.median(col)) for col in zip(*rs))
        plan = plans[kind]
        out.update({f"{kind}_ms_per_finger": wall, f"{kind}_cpu_ms_per_finger": cpu,
                    f"{kind}_total_ms_per_finger": total, f"{kind}_status": plan.status.value,
                    f"{kind}_fingers": len(plan.fingers), f"{kind}_knots": plan.grasp.master.iterations,
                    f"{kind}_fallbacks": plan.grasp.master.fallbacks,
                    f"{kind}_final_error_m": float(plan.grasp.master.errors[-1])})
    return out
