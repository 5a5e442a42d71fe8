"""Property tests of the advisory core and a cross-check of cvxopt against OSQP."""

from __future__ import annotations

import math

import clarabel  # type: ignore[import-untyped]
import numpy as np
import pytest
import scipy.sparse as sp
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import linprog

from advisory.follower import (
    FollowerQP,
    build_follower_qp,
    gap_constraint_feasible_eq33,
    gap_matrix_eq18,
    optimize_platoon,
    solve_hard_cvxopt,
    solve_soft_cvxopt,
)
from advisory.leader import leader_speed
from advisory.messages import AdvisoryParams, PlatoonTask, SolverStatus, VehicleState

P = AdvisoryParams()
TOL = 1e-7


@st.composite
def platoon_tasks(draw: st.DrawFn) -> PlatoonTask:
    s_max = draw(st.floats(8.0, 30.0))
    # speeds a little above the limit too, but brakeable to it in one step
    speed = st.floats(0.0, s_max + 0.99 * abs(P.a_brk) * P.dt_s)
    n = draw(st.integers(1, 12))
    d = draw(st.floats(0.0, 150.0))
    vehicles = []
    for i in range(n + 1):
        length = draw(st.floats(3.0, 12.0))
        vehicles.append(
            VehicleState(vehicle_id=f"v{i}", distance=d, speed=draw(speed), length=length)
        )
        d += length + draw(st.floats(0.0, 60.0))
    window = draw(st.integers(0, 3))
    t_avail = draw(st.floats(-1.0, 120.0))
    lead = vehicles[0]
    adv, _ = leader_speed(lead.distance, lead.speed, s_max, window, t_avail, P)
    return PlatoonTask(
        signal_id="J",
        tick=1,
        platoon_id="p",
        lane_id="L",
        window=window,
        issued_at=1.0,
        valid_until=4.0,
        speed_limit=s_max,
        leader=lead,
        leader_advisory=adv,
        followers=tuple(vehicles[1:]),
    )


def within_limits(speed: float, now: float, s_max: float) -> bool:
    lo = max(0.0, now + P.a_brk * P.dt_s)
    hi = min(s_max, now + P.a_acc * P.dt_s)
    return math.isfinite(speed) and 0.0 <= speed <= s_max + TOL and lo - TOL <= speed <= hi + TOL


def independently_feasible(task: PlatoonTask) -> bool:
    """LP feasibility of eq 33 within the speed limits, built from the raw states."""
    vs = (task.leader, *task.followers)
    n = len(task.followers)
    dt = P.dt_s
    s = np.array([v.speed for v in task.followers])
    # variables: advised speeds of the followers; leader moves (S_L + S_L,adv)/2 * dt
    lo = np.maximum(0.0, s + P.a_brk * dt)
    hi = np.minimum(task.speed_limit, s + P.a_acc * dt)
    a_ub = np.zeros((n, n))
    b_ub = np.zeros(n)
    move_lead = (task.leader.speed + task.leader_advisory) / 2.0 * dt
    for i in range(n):
        prev, cur = vs[i], vs[i + 1]
        gap = cur.distance - prev.distance - prev.length
        target = cur.speed * P.time_gap_s + P.standstill_gap_m
        # gap + move_prev - move_cur >= target, move = (S + S_adv)/2 dt
        move_prev_const = move_lead if i == 0 else prev.speed / 2.0 * dt
        a_ub[i, i] += dt / 2.0
        if i > 0:
            a_ub[i, i - 1] -= dt / 2.0
        b_ub[i] = gap + move_prev_const - cur.speed / 2.0 * dt - target
    res = linprog(np.zeros(n), A_ub=a_ub, b_ub=b_ub + 1e-9, bounds=list(zip(lo, hi, strict=True)))
    return bool(res.status == 0)


@settings(max_examples=300, deadline=None)
@given(platoon_tasks())
def test_every_advisory_is_safe_and_gaps_hold_when_feasible(task: PlatoonTask) -> None:
    assert within_limits(task.leader_advisory, task.leader.speed, task.speed_limit)
    advs = optimize_platoon(task)
    assert [a.vehicle_id for a in advs] == [f.vehicle_id for f in task.followers]
    for a, f in zip(advs, task.followers, strict=True):
        assert within_limits(a.speed, f.speed, task.speed_limit), (a, f)
    feasible = independently_feasible(task)
    assert gap_constraint_feasible_eq33(build_follower_qp(task)) == feasible
    if feasible:
        assert {a.status for a in advs} == {SolverStatus.OPTIMAL}
        vs = (task.leader, *task.followers)
        speeds_adv = [task.leader_advisory, *(a.speed for a in advs)]
        for i in range(1, len(vs)):
            prev, cur = vs[i - 1], vs[i]
            d_prev = prev.distance - (prev.speed + speeds_adv[i - 1]) / 2.0 * P.dt_s
            d_cur = cur.distance - (cur.speed + speeds_adv[i]) / 2.0 * P.dt_s
            target = cur.speed * P.time_gap_s + P.standstill_gap_m
            assert d_cur - d_prev - prev.length >= target - 1e-6
    else:
        assert {a.status for a in advs} <= {SolverStatus.SOFTENED, SolverStatus.FALLBACK}


def reference_solve(
    big_p: np.ndarray, q: np.ndarray, g: np.ndarray, h: np.ndarray
) -> tuple[np.ndarray, float]:
    """Clarabel (an independent interior-point solver), used only here, at tight tolerances."""
    settings = clarabel.DefaultSettings()
    settings.verbose = False
    settings.tol_gap_abs = settings.tol_gap_rel = 1e-12
    settings.tol_feas = 1e-12
    settings.max_iter = 500
    solver = clarabel.DefaultSolver(
        sp.triu(sp.csc_matrix(big_p), format="csc"),
        q,
        sp.csc_matrix(g),
        h,
        [clarabel.NonnegativeConeT(h.shape[0])],
        settings,
    )
    res = solver.solve()
    assert str(res.status) in ("Solved", "AlmostSolved"), res.status
    x = np.asarray(res.x)
    z = np.asarray(res.z)
    # Interior-point points are ~1e-5 accurate on badly scaled soft problems; refine with the
    # equality-constrained KKT system of Clarabel's own active set (dual > slack), kept only
    # when it certifies optimality (feasible, multipliers >= 0).
    active = np.flatnonzero(z > np.asarray(res.s))
    n, m = x.shape[0], active.shape[0]
    kkt = np.block([[big_p, g[active].T], [g[active], np.zeros((m, m))]])
    sol = np.linalg.lstsq(kkt, np.concatenate([-q, h[active]]), rcond=None)[0]
    lam = sol[n:]
    lam_tol = 1e-9 * (1.0 + float(np.max(np.abs(lam), initial=0.0)))
    if np.all(g @ sol[:n] <= h + 1e-7 * (1.0 + np.abs(h))) and np.all(lam >= -lam_tol):
        x = sol[:n]
    return x, float(0.5 * x @ big_p @ x + q @ x)


def random_task(rng: np.random.Generator) -> PlatoonTask:
    """A platoon-like random task: speeds spread around a common speed, gaps around CTG."""
    s_max = float(rng.uniform(8.0, 30.0))
    n = int(rng.integers(1, 21))
    v0 = float(rng.uniform(0.0, s_max))
    d = float(rng.uniform(0.0, 100.0))
    vs = []
    for i in range(n + 1):
        speed = float(np.clip(v0 + rng.normal(0.0, 2.0), 0.0, s_max))
        vs.append(VehicleState(vehicle_id=f"v{i}", distance=d, speed=speed))
        target = speed * P.time_gap_s + P.standstill_gap_m
        d += 5.0 + max(0.5, target * float(rng.uniform(0.8, 2.5)) + float(rng.normal(0.0, 1.0)))
    adv = float(np.clip(vs[0].speed + rng.uniform(-4.5, 2.6), 0.0, s_max))
    return PlatoonTask(
        signal_id="J",
        tick=1,
        platoon_id="p",
        lane_id="L",
        window=1,
        issued_at=1.0,
        valid_until=4.0,
        speed_limit=s_max,
        leader=vs[0],
        leader_advisory=adv,
        followers=tuple(vs[1:]),
    )


def slack_form(qp: FollowerQP, penalty: float) -> tuple[np.ndarray, ...]:
    """The softened problem in its textbook slack form, independent of ``build_soft_qp``.

    Variables [u; w] with the scaled slack s = w / sqrt(penalty): min J + w'w s.t.
    Y + s >= 0, s >= 0 and eq 32 (well conditioned for the reference solver).
    """
    n = qp.n
    bm = gap_matrix_eq18(n, qp.dt)
    eye, zero = np.eye(n), np.zeros((n, n))
    inv = 1.0 / np.sqrt(penalty)
    big_p = np.block([[2.0 * bm.T @ bm, zero], [zero, 2.0 * eye]])
    q = np.concatenate([2.0 * bm.T @ qp.const, np.zeros(n)])
    g = np.block([[-bm, -inv * eye], [eye, zero], [-eye, zero], [zero, -eye]])
    h = np.concatenate([qp.const, qp.hi, -qp.lo, np.zeros(n)])
    return big_p, q, g, h


def soft_objective(task: PlatoonTask, u: np.ndarray) -> float:
    """J + penalty * s's at the optimal slack s = max(0, -Y) for these controls (from scratch)."""
    vs = (task.leader, *task.followers)
    moves = [(task.leader.speed + task.leader_advisory) / 2.0, *u.tolist()]
    total = 0.0
    for i in range(1, len(vs)):
        gap = vs[i].distance - vs[i - 1].distance - vs[i - 1].length
        y = gap + (moves[i - 1] - moves[i]) * P.dt_s - (vs[i].speed * P.time_gap_s + 2.0)
        total += y * y + P.soft_gap_penalty * min(y, 0.0) ** 2
    return total


@pytest.mark.slow
def test_cvxopt_matches_clarabel_on_random_platoons() -> None:
    """Followers' controls and objective agree to 1e-6 relative (slacks are auxiliary).

    cvxopt runs the production path (solve_hard_cvxopt / solve_soft_cvxopt, whose soft
    problem is in v = Y + s form); Clarabel solves the eq 26/32/33 matrices, or the slack form
    written independently here.
    """
    rng = np.random.default_rng(20240601)
    kinds = {"hard": 0, "soft": 0}
    for _ in range(1000):
        task = random_task(rng)
        qp = build_follower_qp(task)
        n = qp.n
        hard = gap_constraint_feasible_eq33(qp)
        mats = (qp.P, qp.q, qp.G, qp.h) if hard else slack_form(qp, P.soft_gap_penalty)
        kinds["hard" if hard else "soft"] += 1
        u_cvx = solve_hard_cvxopt(qp) if hard else solve_soft_cvxopt(qp, P.soft_gap_penalty)
        assert u_cvx is not None
        x_ref, _ = reference_solve(*mats)
        u_ref = x_ref[:n]
        assert np.max(np.abs(u_cvx - u_ref)) <= 1e-6 * max(1.0, float(np.max(np.abs(u_ref))))
        j_cvx, j_ref = soft_objective(task, u_cvx), soft_objective(task, u_ref)
        assert abs(j_cvx - j_ref) <= 1e-6 * max(1.0, abs(j_ref))
        if hard:  # the hard optimum has Y >= 0, so J is the plain eq 25 cost
            assert j_cvx == pytest.approx(qp.objective(u_cvx), rel=1e-9, abs=1e-9)
    assert min(kinds.values()) >= 100  # both problem kinds were exercised
