"""Measure, with pymunk directly, the pymunk behaviour the engine relies on.

Every number of ``docs/pymunk_behaviour.md`` (and of the engine comments that cite it) is
printed by this script; the section numbers below are that page's. Run::

    python benchmarks/pymunk_behaviour.py

It uses only pymunk and numpy (not stent_pymunk), takes a few seconds, and prints one table
per section with the pymunk and Munk2D versions. Not for clinical use.
"""

from __future__ import annotations

import hashlib
import math
import platform
import sys

import numpy as np
import pymunk
from pymunk.batch import BodyFields, Buffer, get_space_bodies


def _space(damping: float = 1.0, slop: float = 0.1) -> pymunk.Space:
    s = pymunk.Space()
    s.gravity = (0.0, 0.0)
    s.damping = damping
    s.collision_slop = slop
    return s


def spring_amplification(omega_dt: float, dt: float = 0.01, steps: int = 4000) -> float:
    """§1.2: max |x| / x0 of an undamped spring tying one body (m = 1) to the static body."""
    s = _space()
    k = (omega_dt / dt) ** 2
    b = pymunk.Body(1.0, math.inf)
    b.position = (11.0, 0.0)  # rest length 10, x0 = 1
    s.add(b, pymunk.DampedSpring(s.static_body, b, (0, 0), (0, 0), 10.0, k, 0.0))
    amp = 0.0
    for _ in range(steps):
        s.step(dt)
        x = abs(b.position.x - 10.0)
        if not math.isfinite(x) or x > 1e12:
            return math.inf
        amp = max(amp, x)
    return amp


def rotary_amplification(omega_dt: float, moment: float, dt: float = 0.01) -> float:
    """§1.2: the same for a ``DampedRotarySpring`` (omega^2 = k / I against the static body)."""
    s = _space()
    b = pymunk.Body(1.0, moment)
    b.angle = 1.0
    k = (omega_dt / dt) ** 2 * moment
    s.add(b, pymunk.DampedRotarySpring(s.static_body, b, 0.0, k, 0.0))
    amp = 0.0
    for _ in range(4000):
        s.step(dt)
        a = abs(b.angle)
        if not math.isfinite(a) or a > 1e12:
            return math.inf
        amp = max(amp, a)
    return amp


def pure_damper(c: float = 3.0, m: float = 2.0, dt: float = 1e-3) -> float:
    """§1.2: velocity after 1 s of a damper alone (initial 1), to compare with exp(-c/m)."""
    s = _space()
    b = pymunk.Body(m, math.inf)
    b.position = (10.0, 0.0)
    b.velocity = (1.0, 0.0)
    s.add(b, pymunk.DampedSpring(s.static_body, b, (0, 0), (0, 0), 10.0, 0.0, c))
    for _ in range(round(1.0 / dt)):
        s.step(dt)
    return float(b.velocity.x)


def relaxation_time(c_dt_m: float, dt: float = 1e-3, k_dt2_m: float = 0.01, t_cap=200.0):
    """§1.2: 1/e time of an over-damped spring in pymunk and in continuous time, s."""
    m = 1.0
    k, c = k_dt2_m * m / dt**2, c_dt_m * m / dt
    s = _space()
    b = pymunk.Body(m, math.inf)
    b.position = (11.0, 0.0)
    s.add(b, pymunk.DampedSpring(s.static_body, b, (0, 0), (0, 0), 10.0, k, c))
    t_pm = math.inf
    for i in range(1, round(t_cap / dt) + 1):
        s.step(dt)
        if b.position.x - 10.0 <= math.exp(-1.0):
            t_pm = i * dt
            break
    # Continuous time: the slow root of m s^2 + c s + k dominates once the fast one has died;
    # the exact 1/e time from x(0) = 1, v(0) = 0 is found on a fine grid.
    disc = math.sqrt(c * c - 4 * k * m)
    s1, s2 = (-c + disc) / (2 * m), (-c - disc) / (2 * m)
    t = np.linspace(0, 10 * -1 / s1, 200001)
    x = (s2 * np.exp(s1 * t) - s1 * np.exp(s2 * t)) / (s2 - s1)
    t_exact = float(t[np.argmax(x <= math.exp(-1.0))])
    return t_pm, t_exact


def drag_bias(damping: float = 1e-3, dt: float = 1e-3) -> float:
    """§1.3: contact force / spring force for a spring pressing a body onto a static wall."""
    s = _space(damping=damping, slop=1e-3)
    wall = pymunk.Segment(s.static_body, (0, -5), (0, 5), 0.0)
    b = pymunk.Body(1.0, math.inf)
    b.position = (1.0, 0.0)
    ball = pymunk.Circle(b, 1.0)
    spring = pymunk.DampedSpring(s.static_body, b, (10, 0), (0, 0), 20.0, 100.0, 5.0)
    s.add(wall, b, ball, spring)
    for _ in range(20000):
        s.step(dt)
    jn = []
    b.each_arbiter(lambda arb: jn.append(abs(arb.total_impulse.x)))
    f_spring = 100.0 * (20.0 - (10.0 - b.position.x))
    return sum(jn) / dt / f_spring


def force_func_exception(dt: float = 1e-3) -> tuple[int, float, float]:
    """§1.4: (unraisable errors seen, body speed after one step, speed with the default law)."""
    seen = []
    old = sys.unraisablehook
    sys.unraisablehook = lambda info: seen.append(info.exc_type)

    def law(_spring, _dist):
        raise ValueError("a broken law")

    speeds = []
    try:
        for broken in (True, False):
            s = _space()
            b = pymunk.Body(1.0, math.inf)
            b.position = (11.0, 0.0)
            sp = pymunk.DampedSpring(s.static_body, b, (0, 0), (0, 0), 10.0, 100.0, 0.0)
            if broken:
                sp.force_func = law
            s.add(b, sp)
            s.step(dt)
            speeds.append(abs(b.velocity.x))
    finally:
        sys.unraisablehook = old
    return len(seen), speeds[0], speeds[1]


def rotary_not_wrapped(k: float = 10.0, moment: float = 1.0, dt: float = 1e-3):
    """§2.3: angular speed after one step with ``a.angle - b.angle = -2 pi`` and rest 0."""
    s = _space()
    b = pymunk.Body(1.0, moment)
    b.angle = 2 * math.pi  # same orientation as angle 0
    s.add(b, pymunk.DampedRotarySpring(s.static_body, b, 0.0, k, 0.0))
    s.step(dt)
    return abs(b.angular_velocity), k * 2 * math.pi * dt / moment


def closing_pair(n: int = 8) -> tuple[float, float]:
    """§2.3: largest |(a.angle - b.angle) - rest| over a ring's pairs, rest = -2 pi / n.

    Bodies carry their edge directions, wrapped (``atan2``) and unwrapped (``np.unwrap``).
    """
    ph = 2 * math.pi * np.arange(n) / n
    xy = np.c_[np.cos(ph), np.sin(ph)]
    e = np.roll(xy, -1, axis=0) - xy
    out = []
    for ang in (np.arctan2(e[:, 1], e[:, 0]), np.unwrap(np.arctan2(e[:, 1], e[:, 0]))):
        bodies = [pymunk.Body(1.0, 1.0) for _ in range(n)]
        for bd, a in zip(bodies, ang, strict=True):
            bd.angle = float(a)
        rel = [bodies[i - 1].angle - bodies[i].angle for i in range(n)]
        out.append(max(abs(r + 2 * math.pi / n) for r in rel))
    return out[0], out[1]


def _ring(space, n, radius, gap_r, k, group, r_seg, m=1.0):
    """Construction A (docs/pymunk_behaviour.md §0), a ring of ``n`` nodes; returns bodies."""
    ph = 2 * math.pi * np.arange(n) / n
    rest = np.c_[np.cos(ph), np.sin(ph)] * radius
    L0 = 2 * radius * math.sin(math.pi / n)
    e = np.roll(rest, -1, axis=0) - rest
    ang = np.unwrap(np.arctan2(e[:, 1], e[:, 0]))
    bodies = []
    for i in range(n):
        bd = pymunk.Body(m, m * L0**2)
        bd.position, bd.angle = tuple(rest[i]), float(ang[i])
        bodies.append(bd)
    cons = []
    for i in range(n):
        a, b = bodies[i], bodies[(i + 1) % n]
        cons.append(pymunk.GrooveJoint(a, b, (0.05 * L0, 0), (3 * L0, 0), (0, 0)))
        cons.append(pymunk.DampedSpring(a, b, (0, 0), (0, 0), L0, k, 0.05 * m / 1e-3))
        h = bodies[i - 1]
        cons.append(pymunk.DampedRotarySpring(h, bodies[i], h.angle - bodies[i].angle, 0.0, 0.0))
    for c in cons:
        c.collide_bodies = False
    segs = []
    for bd in bodies:
        g = gap_r * r_seg
        sg = pymunk.Segment(bd, (g, 0), (L0 - g, 0), r_seg)
        sh = [sg] + ([pymunk.Circle(bd, r_seg)] if gap_r > 0 else [])
        for x in sh:
            x.filter = pymunk.ShapeFilter(group=group)
            x.collision_type = 1
        segs.append(sg)
        space.add(bd, *sh)
    space.add(*cons)
    return bodies, segs, L0


def tip_gap(gap_r: float, dt: float = 1e-3, steps: int = 3000):
    """§3.4: contact-force readout / analytic, rows with the stent as body A, total rows.

    A 10-node stent ring (rest radius 10) expands inside a rigid static 200-gon (radius 9).
    ``gap_r = 0``: segment ``i`` reaches node ``i+1`` (no circle); ``> 0``: it stops
    ``gap_r`` radii short of both nodes and each node has a circle.
    """
    s = _space(slop=1e-3)
    n, k, r = 10, 1e3, 0.05
    bodies, segs, L0 = _ring(s, n, 10.0, gap_r, k, 1, r)
    for bd in bodies:
        bd.position = bd.position * 0.85
    ph = 2 * math.pi * (np.arange(200) + 0.5) / 200
    w = np.c_[np.cos(ph), np.sin(ph)] * (9.0 + 2 * r)
    for i in range(200):
        sw = pymunk.Segment(s.static_body, tuple(w[i]), tuple(w[(i + 1) % 200]), r)
        sw.filter = pymunk.ShapeFilter(group=2)
        s.add(sw)
    g = gap_r * r
    for _ in range(steps):
        p = np.array([bd.position for bd in bodies])
        d = np.hypot(*(np.roll(p, -1, axis=0) - p).T)
        for sg, di in zip(segs, d, strict=True):
            sg.unsafe_set_endpoints((g, 0), (float(di) - (g if gap_r > 0 else 0.0), 0))
        s.step(dt)
    p = np.array([bd.position for bd in bodies])
    L = np.hypot(*(np.roll(p, -1, axis=0) - p).T)
    analytic = float(np.sum(2 * k * (L0 - L) * math.sin(math.pi / n)))
    jn, a_stent, rows = 0.0, 0, 0
    ids = {bd.id for bd in bodies}
    for bd in bodies:
        arbs = []
        bd.each_arbiter(arbs.append)
        jn += sum(abs(a.total_impulse) for a in arbs)
        for a in arbs:
            rows += 1
            a_stent += a.bodies[0].id in ids
    return jn / dt / analytic, a_stent, rows


def penetration(slop: float, dt: float = 1e-3) -> float:
    """§4: penetration left after 5 s of a circle (r = 1) pressed onto a static segment.

    It starts 0.2 deep (more than every slop tried): the bias pushes out only the overlap
    beyond the slop.
    """
    s = _space(slop=slop)
    wall = pymunk.Segment(s.static_body, (-5, 0), (5, 0), 0.0)
    b = pymunk.Body(1.0, math.inf)
    b.position = (0.0, 0.8)
    s.add(wall, b, pymunk.Circle(b, 1.0))
    for _ in range(5000):
        b.force = (0.0, -100.0)
        s.step(dt)
    return 1.0 - float(b.position.y)


def determinism(steps: int = 1000) -> tuple[bool, int, int]:
    """§6: two fresh builds give bit-identical positions; batch rows include the static body."""
    digests, rows = [], 0
    for _ in range(2):
        s = _space(slop=1e-3)
        bodies, segs, _ = _ring(s, 40, 10.0, 0.5, 1e3, 1, 0.05)
        for bd in bodies:
            bd.position = bd.position * 0.85
        anchor = pymunk.Segment(s.static_body, (0, 0), (0.1, 0), 0.01)  # uses the static body
        s.add(anchor)
        for _ in range(steps):
            s.step(1e-3)
        buf = Buffer()
        get_space_bodies(s, BodyFields.POSITION, buf)
        rows = len(np.frombuffer(buf.float_buf())) // 2
        digests.append(hashlib.sha1(np.array([bd.position for bd in bodies]).tobytes()).digest())
    return digests[0] == digests[1], rows, len(bodies)


def main() -> None:
    """Print every table."""
    print(
        f"pymunk {pymunk.version}, Munk2D/Chipmunk {pymunk.chipmunk_version}, numpy "
        f"{np.__version__}, Python {platform.python_version()}, {platform.machine()}"
    )
    print("\n§1.2 undamped spring, one body to the static body, dt = 0.01: max |x| / x0")
    for w in (1.5, 1.9, 1.99, 2.01):
        print(f"  omega dt = {w:<5} {spring_amplification(w):.4g}")
    print("§1.2 undamped rotary spring: max |angle| / angle0")
    for moment in (1.0, 0.01):
        for w in (1.99, 2.01):
            print(f"  I = {moment:<5} omega dt = {w:<5} {rotary_amplification(w, moment):.4g}")
    v = pure_damper()
    print(f"§1.2 pure damper c = 3, m = 2: v(1 s) = {v:.8f}, exp(-1.5) = {math.exp(-1.5):.8f}")
    print("§1.2 over-damped spring, k dt^2 / m = 0.01, dt = 1e-3: 1/e time, s")
    print("  c dt / m   pymunk     exact     ratio")
    for e in (0.5, 1.0, 2.0, 5.0, 10.0):
        tp, te = relaxation_time(e)
        tps = "never" if math.isinf(tp) else f"{tp:.3f}"
        print(f"  {e:<8}   {tps:<9}  {te:.3f}     {tp / te:.2f}")
    r = drag_bias()
    print(
        f"§1.3 space.damping = 1e-3, dt = 1e-3: contact / spring force = {r:.4f} "
        f"(damping^dt = {1e-3**1e-3:.4f})"
    )
    n_err, v_bad, v_ok = force_func_exception()
    print(
        f"§1.4 force_func raising: {n_err} unraisable error(s), speed after one step "
        f"{v_bad:g} (default law: {v_ok:g})"
    )
    w, w_expect = rotary_not_wrapped()
    print(
        f"§2.3 rotary spring at a.angle - b.angle = -2 pi, rest 0: |w| after one step = "
        f"{w:.6g} (k 2 pi dt / I = {w_expect:.6g}; 0 if angles were wrapped)"
    )
    wr, un = closing_pair()
    print(
        f"§2.3 8-node ring, rest = -2 pi / N for every pair: worst pair off by {wr:.4f} rad "
        f"(wrapped angles), {un:.4f} rad (unwrapped); 2 pi = {2 * math.pi:.4f}"
    )
    print(
        "§3.4/§3.5 10-node stent in a rigid 200-gon: readout / analytic, arbiters with the "
        "stent as body A / all"
    )
    for g in (0.0, 0.5, 1.0):
        ratio, a_st, rows = tip_gap(g)
        print(f"  tip gap {g} r: {ratio:.4f}   {a_st} / {rows}")
    print("§4 resting penetration of a pressed circle vs collision_slop")
    for sl in (0.1, 0.01, 0.001):
        print(f"  slop {sl:<6} penetration {penetration(sl):.4g}")
    same, rows, n = determinism()
    print(
        f"§6 two fresh builds, 1000 steps: positions bit-identical = {same}; "
        f"get_space_bodies rows = {rows} for {n} dynamic bodies"
    )


if __name__ == "__main__":
    main()
