"""Plain NumPy/SciPy reference implementation of couplersim's physical model.

This is the slow, readable oracle: the same physics as the Rust core (PRODUCT.md §2), written
independently, the way an engineer would write it with SciPy's explicit Runge–Kutta stepper
(``scipy.integrate.RK45``, the integrator behind ``solve_ivp``). It does not import couplersim.
It is used

* as an independent oracle in the tests (``tests/python/test_scipy_oracle.py``): peak
  interface forces and energy figures must agree with couplersim;
* in benchmark B2 (speed ratio against couplersim on the 25 km/h heavy collision).

Input: the model as a dict in the core's serde form (``TrainModel.to_dict()``).

Model
-----
Sign convention: one track coordinate, positive in the moving direction. An interface's
deflection is ``u_rear - u_front`` (positive in compression), its force positive when
compressive; it pushes the rear car back and the front car forward.

* Cars are rigid masses: ``m a = sum of interface forces + friction``.
* Interfaces are assemblies of elements: members of a *parallel* group share the deflection and
  add their forces; members of a *series* share one force and carry no mass. The common force
  of a series is found at every right-hand-side evaluation by ``scipy.optimize.brentq`` on the
  monotone sum of the members' deflections at that force. A rate-dependent member of a series
  (hydraulic buffer, damper) has its own stroke as an ODE state; its stroke rate follows from
  the common force by inverting its force law.
* Element laws are piecewise linear in the tabulated data; see the classes below.
* Braked cars: friction ``mu(|v|) m g`` against the sliding direction; a car at rest sticks
  while the coupler forces stay within ``static_mu m g``. Unbraked cars run free.

History
-------
Plastic strokes, the rubber buffer's neutral-line anchor, bolt fracture and stick/slip are
history. Every right-hand-side evaluation reads the *committed* history and never changes it;
after each accepted step of the stepper the history is updated from the state at the step end
(``System.commit``). Three switches change the right-hand side at once and are located on the
step's dense output (bisection to ``event_tol``), the step ending just past them: a tube that
triggers (its chain drops from the trigger force to the plateau), a bolt that breaks, a
sliding car whose speed crosses zero (it sticks, its speed set to zero, or slides back). After
those, and when a car starts to slide, the integrator is restarted from the committed state.
Everything else (a rubber buffer reversing, a plastic flow ending) is placed at the end of the
step in which it happened, so the step is bounded (``max_step``).

Energy
------
ODE states integrate the work done on each interface (``F * deflection rate``), on each
rate-dependent element and by the brakes. ``absorbed_car_bodies_j`` is the work of the
elements in the ``car_body`` category (for car bodies, crush elements, springs and gaps exact
from their state: collapse curve up to the largest crush, elastic back from there);
``absorbed_couplers_j`` is the work on the interfaces minus that, i.e. everything else the
interfaces took, including what a massless chain dissipates when it jumps (a tube that
triggers, a bolt that breaks). The balance ``E0 = E_kin + W_interfaces + W_friction`` then
closes to the integration tolerance. ``element_work_j`` (per element) is a by-product: exact
where the state defines it, else summed per step with the trapezoidal rule on the element's
own path (rubber, tube, bolt), which is not exact where a chain jumps at once.
"""

from __future__ import annotations

import bisect
import math
import time
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from scipy.integrate import DOP853, RK45
from scipy.optimize import brentq

#: Stand-in for an unbounded deflection (a plateau that flows, a gap that opens), m.
BIG = 1.0e3

STUCK = 0  # braked car at rest, held by static friction
FREE = 2  # unbraked car
# sliding cars: +1 / -1 (the sliding direction)


# ============================================================================ tables


class Curve:
    """y(x), piecewise linear between knots, extended linearly with the end segments."""

    def __init__(self, x: Sequence[float], y: Sequence[float]) -> None:
        self.x = [float(v) for v in x]
        self.y = [float(v) for v in y]
        if len(self.x) != len(self.y) or len(self.x) < 2:
            raise ValueError("a curve needs at least 2 points and as many y as x")
        self.n = len(self.x)
        # integral of y from x[0] to each knot (exact for the interpolant)
        self.cum = [0.0]
        for i in range(1, self.n):
            self.cum.append(self.cum[-1] + 0.5 * (self.y[i] + self.y[i - 1]) * (self.x[i] - self.x[i - 1]))

    def seg(self, x: float) -> int:
        """Index i of the segment [x_i, x_i+1] used at x (the end segments extrapolate)."""
        i = bisect.bisect_right(self.x, x) - 1
        return min(max(i, 0), self.n - 2)

    def __call__(self, x: float) -> float:
        i = self.seg(x)
        x0, x1, y0, y1 = self.x[i], self.x[i + 1], self.y[i], self.y[i + 1]
        return y0 + (y1 - y0) * (x - x0) / (x1 - x0)

    def slope(self, x: float) -> float:
        i = self.seg(x)
        return (self.y[i + 1] - self.y[i]) / (self.x[i + 1] - self.x[i])

    def integral(self, a: float, b: float) -> float:
        """Exact integral of the interpolant over [a, b]."""
        return self._antiderivative(b) - self._antiderivative(a)

    def _antiderivative(self, x: float) -> float:
        i = self.seg(x)
        dx = x - self.x[i]
        return self.cum[i] + self.y[i] * dx + 0.5 * self.slope(x) * dx * dx

    def first_reach(self, x0: float, target: float, x_end: float = math.inf) -> float | None:
        """Smallest x in [x0, x_end] with y(x) >= target, or None (the curve need not be
        monotone: a softening plateau)."""
        xa, ya = x0, self(x0)
        if ya >= target:
            return x0
        i = self.seg(x0)
        while True:
            last = i >= self.n - 2
            if last:  # the last segment, extended beyond the last knot
                s = self.slope(self.x[-1])
                if s <= 0.0:
                    return None
                x = xa + (target - ya) / s
                return x if x <= x_end else None
            xb, yb = self.x[i + 1], self.y[i + 1]
            if xb > x_end:
                yb_end = self(x_end)
                if yb_end >= target:
                    return xa + (target - ya) * (x_end - xa) / (yb_end - ya)
                return None
            if yb >= target:
                return xa + (target - ya) * (xb - xa) / (yb - ya)
            xa, ya = xb, yb
            i += 1

    def inverse(self, target: float) -> float:
        """Smallest x with y(x) >= target for a non-decreasing curve, extrapolating the end
        segments; -inf / +inf where a flat end segment never gets there."""
        y = self.y
        if target <= y[0]:
            s = (y[1] - y[0]) / (self.x[1] - self.x[0])
            if s > 0.0:
                return self.x[0] + (target - y[0]) / s
            return self.x[0] if target == y[0] else -math.inf
        if target > y[-1]:
            s = (y[-1] - y[-2]) / (self.x[-1] - self.x[-2])
            return self.x[-1] + (target - y[-1]) / s if s > 0.0 else math.inf
        j = bisect.bisect_left(y, target)  # first knot with y >= target (j >= 1)
        x0, x1, y0, y1 = self.x[j - 1], self.x[j], y[j - 1], y[j]
        return x1 if y1 == y0 else x0 + (target - y0) * (x1 - x0) / (y1 - y0)


# ============================================================================ static elements
#
# A static element's force depends on its deflection d and its committed history:
#   force(d)       trial force from the committed history (never changes it)
#   deflection(F)  the smallest deflection at which it carries F (±BIG: it never does)
#   commit(d)      make the state at d the committed history; returns True when that changes
#                  the element's law at d itself (a trigger, a fracture)
#   work           work done on it so far: exact from the state where the law allows (spring,
#                  gap, crush, car body), else the trapezoidal rule per commit on its own path
#                  (rubber, tube, bolt; inexact where a chain jumps at once)


class StaticElement:
    rate = False

    def __init__(self, name: str, category: str) -> None:
        self.name = name
        self.category = category
        self.work = 0.0
        self.d_c = 0.0  # committed deflection
        self.f_c = 0.0  # committed force

    def force(self, d: float) -> float:
        raise NotImplementedError

    def deflection(self, f: float) -> float:
        raise NotImplementedError

    def record(self, d: float) -> None:
        f = self.force(d)
        self.work += 0.5 * (self.f_c + f) * (d - self.d_c)
        self.d_c, self.f_c = d, f

    def commit(self, d: float) -> bool:
        self.record(d)
        return False

    def jumps_at(self, d: float) -> bool:
        """Would committing deflection d change the law at d itself (trigger, fracture)?"""
        return False


class LinearSpring(StaticElement):
    def __init__(self, name: str, category: str, k: float) -> None:
        super().__init__(name, category)
        self.k = k

    def force(self, d: float) -> float:
        return self.k * d

    def record(self, d: float) -> None:
        self.d_c, self.f_c = d, self.force(d)
        self.work = 0.5 * self.k * d * d

    def deflection(self, f: float) -> float:
        return f / self.k


class Gap(StaticElement):
    """Contact: no force while d < gap, k (d - gap) once closed; no tension."""

    def __init__(self, name: str, category: str, gap: float, k: float) -> None:
        super().__init__(name, category)
        self.gap, self.k = gap, k

    def force(self, d: float) -> float:
        return self.k * max(d - self.gap, 0.0)

    def record(self, d: float) -> None:
        self.d_c, self.f_c = d, self.force(d)
        self.work = 0.5 * self.k * max(d - self.gap, 0.0) ** 2

    def deflection(self, f: float) -> float:
        if f > 0.0:
            return self.gap + f / self.k
        return self.gap if f == 0.0 else -BIG


class Crush(StaticElement):
    """Rigid-plastic crush at `force` (regularised by a stiff elastic k); irreversible; no tension."""

    def __init__(self, name: str, category: str, force: float, k: float) -> None:
        super().__init__(name, category)
        self.fy, self.k = force, k
        self.p = 0.0  # plastic deflection

    def force(self, d: float) -> float:
        f = self.k * (d - self.p)
        return self.fy if f > self.fy else max(f, 0.0)

    def deflection(self, f: float) -> float:
        if f < 0.0:
            return -BIG
        return self.p + f / self.k if f <= self.fy else BIG

    def commit(self, d: float) -> bool:
        f = self.force(d)
        if self.k * (d - self.p) > self.fy:
            self.p = d - self.fy / self.k
        self.d_c, self.f_c = d, f
        self.work = 0.5 * f * f / self.k + self.fy * self.p  # elastic + plastic
        return False


class RubberBuffer(StaticElement):
    """Paper eq. (2). Loading curve L(h), unloading curve U(h) over h in [0, stroke]; between
    them the neutral line n(h) = a_f + k_eq (h - a_d) through the point (a_d, a_f) where the
    motion last reversed. The force is the neutral line kept between the curves,
    clip(n(h), U(h), L(h)). Beyond the stroke the buffer is solid (k_solid on top of the
    force at the stroke); in tension (d < 0) it is a spring k_tension."""

    def __init__(self, name: str, category: str, m: Mapping[str, Any]) -> None:
        super().__init__(name, category)
        self.L = Curve(m["deflection"], m["loading"])
        self.U = Curve(m["deflection"], m["unloading"])
        self.stroke = self.L.x[-1]
        self.k_eq = float(m["k_eq"])
        self.k_solid = float(m["k_solid"])
        self.k_t = float(m["k_tension"])
        # committed history: hysteretic deflection and force, direction of the last motion
        # (+1 compression, -1 extension, 0 none yet) and the anchor of the neutral line
        self.h_c, self.fh_c, self.dir_c = 0.0, 0.0, 0
        self.a_d, self.a_f = 0.0, 0.0

    def _anchor(self, direction: int) -> tuple[float, float]:
        """Anchor of the neutral line for motion in `direction` from the committed state: the
        committed point itself when the motion reverses there."""
        if self.dir_c != 0 and direction != self.dir_c:
            return self.h_c, self.fh_c
        return self.a_d, self.a_f

    def _hys(self, h: float, ad: float, af: float) -> float:
        n = af + self.k_eq * (h - ad)
        return min(max(n, self.U(h)), self.L(h))

    def _direction(self, h: float) -> int:
        if h > self.h_c:
            return 1
        if h < self.h_c:
            return -1
        return self.dir_c

    def force(self, d: float) -> float:
        h = min(max(d, 0.0), self.stroke)
        ad, af = self._anchor(self._direction(h))
        return self._hys(h, ad, af) + self.k_solid * max(d - self.stroke, 0.0) + self.k_t * min(d, 0.0)

    def deflection(self, f: float) -> float:
        if f >= self.fh_c:
            # compression branch: min(n, L) rises from the committed point
            ad, af = self._anchor(1)
            f_top = self._hys(self.stroke, ad, af)
            if f > f_top:
                return self.stroke + (f - f_top) / self.k_solid
            h = max(ad + (f - af) / self.k_eq, self.L.inverse(f))
            return min(max(h, self.h_c), self.stroke)
        # extension branch: max(n, U) falls from the committed point
        ad, af = self._anchor(-1)
        f_bot = self._hys(0.0, ad, af)
        if f < f_bot:
            return (f - f_bot) / self.k_t
        h = min(ad + (f - af) / self.k_eq, self.U.inverse(f))
        return min(max(h, 0.0), self.h_c)

    def commit(self, d: float) -> bool:
        self.record(d)
        h = min(max(d, 0.0), self.stroke)
        direction = self._direction(h)
        self.a_d, self.a_f = self._anchor(direction)
        self.h_c, self.fh_c, self.dir_c = h, self._hys(h, self.a_d, self.a_f), direction
        return False


class DeformationTube(StaticElement):
    """Elastic k up to the trigger force (the overshoot peak), then plastic at the plateau
    force Y(p) over the plastic stroke p, which never recovers; unloads and carries tension
    elastically; solid (k) once the plastic stroke is used up (a design-limit exceedance)."""

    def __init__(self, name: str, category: str, m: Mapping[str, Any]) -> None:
        super().__init__(name, category)
        self.k = float(m["k"])
        self.trigger = float(m["trigger_force"])
        self.Y = Curve(m["plateau_stroke"], m["plateau_force"])
        self.stroke = self.Y.x[-1]
        self.p = 0.0
        self.triggered = False
        self.limit = False

    def _yield(self) -> float:
        return self.Y(self.p) if self.triggered else self.trigger

    def _return_map(self, d: float) -> float:
        """Plastic stroke after flow to total deflection d: the first p >= p_c where the
        elastic line k (d - p) meets the plateau Y(p); the stroke if it never does."""
        g = lambda p: self.k * (d - p) - self.Y(p)  # noqa: E731
        a, ga = self.p, g(self.p)
        if ga <= 0.0:
            return a
        for b in self.Y.x:
            if b <= a:
                continue
            gb = g(b)
            if gb <= 0.0:
                return a + ga * (b - a) / (ga - gb)
            a, ga = b, gb
        return self.stroke

    def force(self, d: float) -> float:
        f = self.k * (d - self.p)
        if self.limit or f <= self._yield():
            return f
        return self.k * (d - self._return_map(d))

    def deflection(self, f: float) -> float:
        if self.limit or f <= self._yield():
            return self.p + f / self.k
        p = self.Y.first_reach(self.p if self.triggered else 0.0, f, self.stroke)
        if p is None or p >= self.stroke:
            return self.stroke + f / self.k
        return p + f / self.k

    def jumps_at(self, d: float) -> bool:
        return not self.triggered and self.k * (d - self.p) > self.trigger

    def commit(self, d: float) -> bool:
        self.record(d)
        if self.limit or self.k * (d - self.p) <= self._yield():
            return False
        self.p = min(self._return_map(d), self.stroke)
        self.limit = self.p >= self.stroke
        newly = not self.triggered
        self.triggered = True
        return newly


class ShearBolt(StaticElement):
    """Elastic k up to the shear force, then broken: no force over the free travel (None:
    unlimited), then an end stop k_end."""

    def __init__(self, name: str, category: str, m: Mapping[str, Any]) -> None:
        super().__init__(name, category)
        self.k = float(m["k"])
        self.fs = float(m["shear_force"])
        self.travel = None if m.get("free_travel") is None else float(m["free_travel"])
        self.k_end = float(m["k_end"])
        self.broken = False
        self.p = 0.0  # deflection at fracture

    def _broken_force(self, p: float, d: float) -> float:
        return 0.0 if self.travel is None else self.k_end * max(d - p - self.travel, 0.0)

    def force(self, d: float) -> float:
        if self.broken:
            return self._broken_force(self.p, d)
        if self.k * d > self.fs:
            return self._broken_force(self.fs / self.k, d)
        return self.k * d

    def deflection(self, f: float) -> float:
        if not self.broken and f <= self.fs:
            return f / self.k
        p = self.p if self.broken else self.fs / self.k
        if self.travel is not None:
            if f > 0.0:
                return p + self.travel + f / self.k_end
            return p + self.travel if f == 0.0 else -BIG
        if f == 0.0 and self.broken:
            return p
        return -BIG if f < 0.0 else BIG

    def jumps_at(self, d: float) -> bool:
        return not self.broken and self.k * d > self.fs

    def commit(self, d: float) -> bool:
        if not self.broken and self.k * d > self.fs:
            # elastic work up to the fracture, released at once (dissipated), then the law
            # of the broken bolt from the fracture point on
            self.work += 0.5 * (self.fs * self.fs / self.k - self.k * self.d_c * self.d_c)
            self.broken, self.p = True, self.fs / self.k
            self.d_c, self.f_c = self.p, 0.0
            self.record(d)
            return True
        self.record(d)
        return False


class CarBody(StaticElement):
    """Car-body end structure: collapse curve C(x) from (0, 0); the first segment's slope is
    the elastic stiffness, used for unloading and tension from the largest crush reached."""

    def __init__(self, name: str, category: str, m: Mapping[str, Any]) -> None:
        super().__init__(name, category)
        self.C = Curve(m["crush"], m["force"])
        self.k_el = (self.C.y[1] - self.C.y[0]) / (self.C.x[1] - self.C.x[0])
        self.d_max = 0.0  # largest crush reached (committed)

    def _plastic(self) -> tuple[float, float]:
        f_max = self.C(self.d_max)
        return f_max, self.d_max - f_max / self.k_el

    def force(self, d: float) -> float:
        if d >= self.d_max:
            return self.C(d)
        _, p = self._plastic()
        return self.k_el * (d - p)

    def deflection(self, f: float) -> float:
        f_max, p = self._plastic()
        if f <= f_max:
            return p + f / self.k_el
        x = self.C.first_reach(self.d_max, f)
        return BIG if x is None else x

    def commit(self, d: float) -> bool:
        self.d_c, self.f_c = d, self.force(d)
        self.d_max = max(self.d_max, d)
        f_max, p = self._plastic()
        # along the collapse curve up to the largest crush, then elastically back to d
        self.work = self.C.integral(0.0, self.d_max) + 0.5 * self.k_el * ((d - p) ** 2 - (self.d_max - p) ** 2)
        return False


# ============================================================================ rate elements
#
# force(s, v): force at stroke s and stroke rate v; velocity(s, F): the stroke rate at which it
# carries F (the inverse in v), with the end stops applied.


class RateElement:
    rate = True

    def __init__(self, name: str, category: str) -> None:
        self.name = name
        self.category = category
        self.work_index = -1  # index of its work quadrature in the state vector

    def force(self, s: float, v: float) -> float:
        raise NotImplementedError

    def velocity(self, s: float, f: float) -> float:
        raise NotImplementedError


class LinearDamper(RateElement):
    def __init__(self, name: str, category: str, c: float) -> None:
        super().__init__(name, category)
        self.c = c

    def force(self, s: float, v: float) -> float:
        return self.c * v

    def velocity(self, s: float, f: float) -> float:
        return f / self.c


class QuadraticDamper(LinearDamper):
    def force(self, s: float, v: float) -> float:
        return self.c * v * abs(v)

    def velocity(self, s: float, f: float) -> float:
        return math.copysign(math.sqrt(abs(f) / self.c), f)


class HydraulicBuffer(RateElement):
    """Paper eq. (3): force map F(s, v) over stroke and stroke velocity (bilinear), its
    zero-velocity row the static force (preload + gas spring): nothing strokes below the
    breakaway force F(0, 0). Above the last tabulated velocity: "clamp", "linear" (the last
    two columns continued) or "quadratic" (damping part grows with (v / v_max)^2). Returns
    with `return_damping` below the static force. Stops at zero stroke and at the end."""

    def __init__(self, name: str, category: str, m: Mapping[str, Any]) -> None:
        super().__init__(name, category)
        self.s = [float(v) for v in m["stroke"]]
        self.v = [float(v) for v in m["velocity"]]
        self.F = [[float(f) for f in row] for row in m["force"]]
        self.c_ret = float(m["return_damping"])
        self.extrapolation = m.get("extrapolation", "quadratic")
        self.s_max = self.s[-1]

    def _columns(self, s: float) -> list[float]:
        """Force at stroke s (clamped to the table) for every tabulated velocity."""
        s = min(max(s, self.s[0]), self.s_max)
        i = min(max(bisect.bisect_right(self.s, s) - 1, 0), len(self.s) - 2)
        t = (s - self.s[i]) / (self.s[i + 1] - self.s[i])
        return [row[i] + t * (row[i + 1] - row[i]) for row in self.F]

    def force(self, s: float, v: float) -> float:
        col = self._columns(s)
        if v < 0.0:
            return col[0] + self.c_ret * v
        vs = self.v
        if v <= vs[-1]:
            j = min(max(bisect.bisect_right(vs, v) - 1, 0), len(vs) - 2)
            return col[j] + (col[j + 1] - col[j]) * (v - vs[j]) / (vs[j + 1] - vs[j])
        if self.extrapolation == "clamp":
            return col[-1]
        if self.extrapolation == "linear":
            return col[-1] + (col[-1] - col[-2]) / (vs[-1] - vs[-2]) * (v - vs[-1])
        return col[0] + (col[-1] - col[0]) * (v / vs[-1]) ** 2

    def velocity(self, s: float, f: float) -> float:
        col = self._columns(s)
        vs = self.v
        if f < col[0]:
            v = (f - col[0]) / self.c_ret
        elif f <= col[-1]:
            j = bisect.bisect_left(col, f)  # columns increase with velocity
            v = 0.0 if j == 0 else vs[j - 1] + (f - col[j - 1]) / (col[j] - col[j - 1]) * (vs[j] - vs[j - 1])
        elif self.extrapolation == "clamp":
            v = math.inf
        elif self.extrapolation == "linear":
            v = vs[-1] + (f - col[-1]) * (vs[-1] - vs[-2]) / (col[-1] - col[-2])
        else:
            v = vs[-1] * math.sqrt((f - col[0]) / (col[-1] - col[0]))
        if (s <= 0.0 and v < 0.0) or (s >= self.s_max and v > 0.0):
            return 0.0
        return v


def make_element(spec: Mapping[str, Any]) -> StaticElement | RateElement:
    name = spec["name"]
    cat = spec.get("category", "coupler")
    m = spec["model"]
    kind = m["kind"]
    if kind == "linear_spring":
        return LinearSpring(name, cat, float(m["k"]))
    if kind == "gap":
        return Gap(name, cat, float(m["gap"]), float(m["k"]))
    if kind == "crush":
        return Crush(name, cat, float(m["force"]), float(m["k"]))
    if kind == "rubber_buffer":
        return RubberBuffer(name, cat, m)
    if kind == "deformation_tube":
        return DeformationTube(name, cat, m)
    if kind == "shear_bolt":
        return ShearBolt(name, cat, m)
    if kind == "car_body":
        return CarBody(name, cat, m)
    if kind == "linear_damper":
        return LinearDamper(name, cat, float(m["c"]))
    if kind == "quadratic_damper":
        return QuadraticDamper(name, cat, float(m["c"]))
    if kind == "hydraulic_buffer":
        return HydraulicBuffer(name, cat, m)
    raise ValueError(f"unknown element kind {kind!r}")


# ============================================================================ assemblies
#
# force(d, rate, y, dy): force at deflection d and rate; series states below read from y and
#   their rates written to dy (and the rate elements' work rates)
# deflection(F): static nodes only, the inverse of the force law
# velocity(s, F): rate nodes inside a series: the deflection rate at which they carry F
# commit(d, rate, y): commit the history below at that state; returns True on a trigger/fracture


class Leaf:
    def __init__(self, element: StaticElement | RateElement) -> None:
        self.el: Any = element
        self.static = not element.rate

    def leaves(self) -> list[Any]:
        return [self.el]

    def force(self, d: float, rate: float, y: Sequence[float], dy: list[float]) -> float:
        el = self.el
        if self.static:
            return el.force(d)
        f = el.force(d, rate)
        dy[el.work_index] = f * rate
        return f

    def deflection(self, f: float) -> float:
        return self.el.deflection(f)

    def velocity(self, s: float, f: float, y: Sequence[float], dy: list[float]) -> float:
        return self.el.velocity(s, f)

    def distribute(self, d: float, rate: float, y: Sequence[float], out: list[tuple[Any, float]]) -> None:
        if self.static:
            out.append((self.el, d))


class Parallel:
    def __init__(self, children: list[Any]) -> None:
        self.children = children
        self.static = all(c.static for c in children)
        self.d_c = 0.0  # committed deflection (start of the inverse search)

    def leaves(self) -> list[Any]:
        return [e for c in self.children for e in c.leaves()]

    def force(self, d: float, rate: float, y: Sequence[float], dy: list[float]) -> float:
        return sum(c.force(d, rate, y, dy) for c in self.children)

    def deflection(self, f: float) -> float:
        # a static parallel group inside a series: solve its forward law for the deflection
        g = lambda x: self.force(x, 0.0, (), []) - f  # noqa: E731
        a, b = _bracket(g, self.d_c, 1e-3)
        return brentq(g, a, b, xtol=1e-13, rtol=1e-12)

    def velocity(self, s: float, f: float, y: Sequence[float], dy: list[float]) -> float:
        g = lambda v: self.force(s, v, y, dy) - f  # noqa: E731
        a, b = _bracket(g, 0.0, 0.1)
        v = brentq(g, a, b, xtol=1e-14, rtol=1e-12)
        self.force(s, v, y, dy)  # leave the rates below consistent with v
        return v

    def distribute(self, d: float, rate: float, y: Sequence[float], out: list[tuple[Any, float]]) -> None:
        out.append((self, d))
        for c in self.children:
            c.distribute(d, rate, y, out)

    def commit(self, d: float) -> bool:
        self.d_c = d
        return False


class Series:
    """Members share one force. `statics`: members without rate elements (their deflections
    at the common force add up to the chain's deflection minus the strokes of the rate
    members); `rates`: (member, index of its stroke state); `kinematic`: the only member of a
    series without static members, which then takes the series' deflection and rate."""

    def __init__(self, statics: list[Any], rates: list[tuple[Any, int]], kinematic: Any | None) -> None:
        self.statics = statics
        self.rates = rates
        self.kinematic = kinematic
        self.static = not rates and kinematic is None
        if kinematic is not None:
            self.static = kinematic.static
        self.F_c = 0.0  # committed common force (start of the search)

    def leaves(self) -> list[Any]:
        out = [e for c in self.statics for e in c.leaves()]
        out += [e for c, _ in self.rates for e in c.leaves()]
        if self.kinematic is not None:
            out += self.kinematic.leaves()
        return out

    def _sum_deflection(self, f: float) -> float:
        return sum(c.deflection(f) for c in self.statics)

    def common_force(self, target: float) -> float:
        """The force at which the static members' deflections add up to `target`."""
        g = lambda f: self._sum_deflection(f) - target  # noqa: E731
        f0 = self.F_c
        tol = 1e-10 * max(abs(f0), 1e4)
        # usual case on a plateau: the force has not moved since the last step
        g_lo, g_hi = g(f0 - tol), g(f0 + tol)
        if g_lo <= 0.0 <= g_hi:
            return f0
        a, b = _bracket(g, f0 + tol if g_hi < 0.0 else f0 - tol, max(1e3, 1e-3 * abs(f0)))
        return brentq(g, a, b, xtol=tol, rtol=1e-14)

    def force(self, d: float, rate: float, y: Sequence[float], dy: list[float]) -> float:
        if self.kinematic is not None:
            return self.kinematic.force(d, rate, y, dy)
        offset = sum(y[j] for _, j in self.rates)
        f = self.common_force(d - offset)
        for child, j in self.rates:
            v = child.velocity(y[j], f, y, dy)
            dy[j] = v
            child.force(y[j], v, y, dy)
        return f

    def deflection(self, f: float) -> float:
        return self._sum_deflection(f)

    def velocity(self, s: float, f: float, y: Sequence[float], dy: list[float]) -> float:
        assert self.kinematic is not None, "a series with static members is not a rate member"
        return self.kinematic.velocity(s, f, y, dy)

    def distribute(self, d: float, rate: float, y: Sequence[float], out: list[tuple[Any, float]]) -> None:
        """Append (element, deflection) for every static element below (and (node, value) for
        the nodes' own search starts) at this state, from the committed history."""
        if self.kinematic is not None:
            self.kinematic.distribute(d, rate, y, out)
            return
        target = d - sum(y[j] for _, j in self.rates)
        f = self.common_force(target)
        defl = [c.deflection(f) for c in self.statics]
        rem = target - sum(defl)
        if abs(rem) > 1e-12 * (1.0 + abs(target)):
            # the force sits at a jump of one member's deflection (a plateau that flows, an
            # open gap, a broken bolt): that member takes what the others leave
            eps = 1e-7 * max(abs(f), 1e3)
            jumps = [c.deflection(f + eps) - c.deflection(f - eps) for c in self.statics]
            j = max(range(len(jumps)), key=jumps.__getitem__)
            defl[j] += rem
        out.append((self, f))
        for c, dk in zip(self.statics, defl):
            c.distribute(dk, 0.0, y, out)
        for child, j in self.rates:
            child.distribute(y[j], child.velocity(y[j], f, y, [0.0] * len(y)), y, out)

    def commit(self, f: float) -> bool:
        self.F_c = f
        return False


def _bracket(g: Any, x0: float, step: float) -> tuple[float, float]:
    """[a, b] with g(a) <= 0 <= g(b) for a non-decreasing g, searching outwards from x0."""
    if g(x0) <= 0.0:
        a = x0
        for _ in range(200):
            b = a + step
            if g(b) >= 0.0:
                return a, b
            a, step = b, 4.0 * step
    else:
        b = x0
        for _ in range(200):
            a = b - step
            if g(a) <= 0.0:
                return a, b
            b, step = a, 4.0 * step
    raise RuntimeError("no bracket for the series equilibrium")


# ============================================================================ the system


class System:
    """The equations of motion of the model, with the committed history of its elements."""

    def __init__(self, model: Mapping[str, Any]) -> None:
        self.g = float(model.get("gravity", 9.81))
        cars = model["cars"]
        self.n = n = len(cars)
        self.names = [c["name"] for c in cars]
        index = {name: i for i, name in enumerate(self.names)}
        self.mass = [float(c["mass"]) for c in cars]
        self.v0 = [float(c.get("velocity", 0.0)) for c in cars]
        fr = model.get("friction", {}) or {}
        self.mu: list[Curve | None] = []
        self.static_limit: list[float] = []
        for c, m in zip(cars, self.mass):
            if c.get("braked", False):
                f = fr[c["friction"]]
                mu0 = f.get("static_mu")
                self.mu.append(Curve(f["speed"], f["mu"]))
                self.static_limit.append((f["mu"][0] if mu0 is None else float(mu0)) * m * self.g)
            else:
                self.mu.append(None)
                self.static_limit.append(0.0)
        # friction regimes: stuck at rest, sliding in a direction (+1 / -1), or free
        self.modes = [FREE if mu is None else (STUCK if v == 0.0 else (1 if v > 0 else -1)) for mu, v in zip(self.mu, self.v0)]

        # state layout: u (n), v (n), strokes of rate members of series, work quadratures of
        # rate elements, interface work, friction work per car
        self._n_strokes = 0
        self._rate_elements: list[RateElement] = []
        self.ifaces = []
        for f in model["interfaces"]:
            rear = None if f["rear"] == "wall" else index[f["rear"]]
            front = None if f["front"] == "wall" else index[f["front"]]
            self.ifaces.append((f["name"], rear, front, self._build(f["assembly"])))
        self.i_s = 2 * n
        self.i_wr = self.i_s + self._n_strokes
        self.i_wi = self.i_wr + len(self._rate_elements)
        self.i_wf = self.i_wi + len(self.ifaces)
        self.size = self.i_wf + n
        # stroke indices were counted from 0: shift them into place
        for _, _, _, root in self.ifaces:
            self._shift(root, self.i_s)
        for q, el in enumerate(self._rate_elements):
            el.work_index = self.i_wr + q
        self.elements = [e for _, _, _, root in self.ifaces for e in root.leaves()]
        self.n_ifaces = len(self.ifaces)
        self.nfev = 0
        self._last: tuple[float, bytes, tuple[list[float], list[float], list[int]]] | None = None

    # -- the assembly tree
    def _build(self, spec: Mapping[str, Any]) -> Any:
        if "element" in spec:
            el = make_element(spec["element"])
            if isinstance(el, RateElement):
                self._rate_elements.append(el)
            return Leaf(el)
        if "parallel" in spec:
            return Parallel([self._build(c) for c in spec["parallel"]])
        members: list[Mapping[str, Any]] = []

        def flatten(children: list[Mapping[str, Any]]) -> None:  # a series in a series is one series
            for c in children:
                if "series" in c:
                    flatten(c["series"])
                else:
                    members.append(c)

        flatten(spec["series"])
        nodes = [self._build(c) for c in members]
        statics = [c for c in nodes if c.static]
        others = [c for c in nodes if not c.static]
        if not statics:
            if len(others) != 1:
                raise ValueError("a series of rate elements only is undetermined")
            return Series([], [], others[0])
        rates = []
        for c in others:
            rates.append((c, self._n_strokes))
            self._n_strokes += 1
        return Series(statics, rates, None)

    def _shift(self, node: Any, offset: int) -> None:
        if isinstance(node, Series):
            node.rates = [(c, j + offset) for c, j in node.rates]
            for c in node.statics:
                self._shift(c, offset)
            for c, _ in node.rates:
                self._shift(c, offset)
            if node.kinematic is not None:
                self._shift(node.kinematic, offset)
        elif isinstance(node, Parallel):
            for c in node.children:
                self._shift(c, offset)

    # -- state
    def initial_state(self) -> np.ndarray:
        y = np.zeros(self.size)
        y[self.n : 2 * self.n] = self.v0
        return y

    def initial_energy(self) -> float:
        return sum(0.5 * m * v * v for m, v in zip(self.mass, self.v0))

    def _kinematics(self, yl: Sequence[float], rear: int | None, front: int | None) -> tuple[float, float]:
        n = self.n
        ur, vr = (yl[rear], yl[n + rear]) if rear is not None else (0.0, 0.0)
        uf, vf = (yl[front], yl[n + front]) if front is not None else (0.0, 0.0)
        return ur - uf, vr - vf

    def _friction(self, j: int, fc: float, v: float) -> tuple[int, float]:
        """Trial friction regime and force of car j under coupler force fc at speed v."""
        mode = self.modes[j]
        mu = self.mu[j]
        if mu is None:
            return FREE, 0.0
        w = self.mass[j] * self.g
        if mode == STUCK:
            if abs(fc) <= self.static_limit[j]:
                return STUCK, -fc
            direction = 1 if fc > 0.0 else -1
            return direction, -direction * max(mu(abs(v)), 0.0) * w
        return mode, -mode * max(mu(abs(v)), 0.0) * w

    def evaluate(self, t: float, y: np.ndarray) -> tuple[list[float], list[float], list[int], list[float]]:
        """Interface forces, coupler force on each car, trial friction regimes and dy/dt."""
        self.nfev += 1
        yl = y.tolist()
        n = self.n
        dy = [0.0] * self.size
        fc = [0.0] * n
        forces = []
        for i, (_, rear, front, root) in enumerate(self.ifaces):
            d, rate = self._kinematics(yl, rear, front)
            f = root.force(d, rate, yl, dy)
            forces.append(f)
            dy[self.i_wi + i] = f * rate
            if rear is not None:
                fc[rear] -= f
            if front is not None:
                fc[front] += f
        modes = []
        for j in range(n):
            v = yl[n + j]
            mode, ff = self._friction(j, fc[j], v)
            modes.append(mode)
            dy[j] = v
            if mode == STUCK:
                dy[n + j] = 0.0
            else:
                dy[n + j] = (fc[j] + ff) / self.mass[j]
                dy[self.i_wf + j] = -ff * v
        self._last = (t, y.tobytes(), (forces, fc, modes))
        return forces, fc, modes, dy

    def interface_force(self, i: int, y: np.ndarray) -> float:
        """Force of interface i alone at state y (from the committed history)."""
        yl = y.tolist()
        _, rear, front, root = self.ifaces[i]
        d, rate = self._kinematics(yl, rear, front)
        return root.force(d, rate, yl, [0.0] * self.size)

    def rhs(self, t: float, y: np.ndarray) -> np.ndarray:
        return np.asarray(self.evaluate(t, y)[3])

    def forces_at(self, t: float, y: np.ndarray) -> tuple[list[float], list[float], list[int]]:
        """Interface forces etc. at (t, y), reusing the stepper's last evaluation when it was
        there (the end of an accepted step)."""
        if self._last is not None and self._last[0] == t and self._last[1] == y.tobytes():
            return self._last[2]
        return self.evaluate(t, y)[:3]

    def distribution(self, y: np.ndarray) -> list[tuple[Any, float]]:
        """(element, deflection) of every static element at state y from the committed history
        (and the search starts of the assembly nodes)."""
        yl = y.tolist()
        out: list[tuple[Any, float]] = []
        for _, rear, front, root in self.ifaces:
            d, rate = self._kinematics(yl, rear, front)
            root.distribute(d, rate, yl, out)
        return out

    def is_event(self, y: np.ndarray, dist: list[tuple[Any, float]] | None = None) -> tuple[bool, list[tuple[Any, float]] | None]:
        """Does state y lie past a switch that changes the right-hand side at once: a sliding
        car whose speed has crossed zero, a tube that triggers, a bolt that breaks? Returns the
        answer and the distribution (computed only when needed)."""
        n = self.n
        for j, mode in enumerate(self.modes):
            if mode in (1, -1) and y[n + j] * mode < 0.0:
                return True, dist
        if dist is None:
            dist = self.distribution(y)
        return any(isinstance(obj, StaticElement) and obj.jumps_at(v) for obj, v in dist), dist

    def commit(self, t: float, y: np.ndarray, dist: list[tuple[Any, float]] | None = None) -> tuple[bool, np.ndarray]:
        """Make the state (t, y) the committed history. Returns whether the right-hand side has
        changed at this state (restart the integrator) and the state, whose speeds may have
        been set to zero where cars stuck."""
        _, fc, trial_modes = self.forces_at(t, y)
        changed = False
        for obj, value in dist if dist is not None else self.distribution(y):
            changed |= obj.commit(value)
        n = self.n
        for j in range(n):
            old = self.modes[j]
            if old == FREE:
                continue
            v = float(y[n + j])
            new = trial_modes[j]
            if old == STUCK and new == STUCK and v != 0.0:
                new = 1 if v > 0.0 else -1  # it slid during the step: it is sliding
            elif old in (1, -1) and v * old < 0.0:
                # the speed crossed zero: stick if the static limit holds, else slide back
                if abs(fc[j]) <= self.static_limit[j]:
                    y[self.i_wf + j] += 0.5 * self.mass[j] * v * v  # the brake takes the rest
                    y[n + j] = 0.0
                    new = STUCK
                else:
                    new = 1 if fc[j] > 0.0 else -1
            if new != old:
                self.modes[j] = new
                changed = True
        self._last = None  # the history has moved: the cached evaluation is stale
        return changed, y


# ============================================================================ driver


def simulate_reference(
    model: Mapping[str, Any],
    t_end: float,
    rtol: float = 1e-6,
    atol: float = 1e-9,
    *,
    method: str = "RK45",
    max_step: float = 1e-3,
    event_tol: float = 1e-7,
    peak_samples: int = 3,
) -> dict[str, Any]:
    """Simulate `model` (the core's serde dict) from 0 to `t_end` s with SciPy's `method`
    ("RK45" or "DOP853") stepped one accepted step at a time.

    `rtol`, `atol`: tolerances; `atol` applies to displacements (m), speeds (m/s) and strokes
    (m); the work quadratures get `rtol` times the initial energy as their absolute tolerance.
    `max_step`: largest step, s. History moves only at step ends, so a reversal of a rubber
    buffer or the end of a plastic flow is placed up to one step late; the error this makes
    falls with the square of the step (about 1e-4 of the figures at 1 ms) and is not seen by
    the error estimate, so the step must be bounded. `event_tol`: width (s) to which the
    switches that change the right-hand side at once (tube trigger, bolt fracture, a sliding
    car's speed crossing zero) are located on the dense output. `peak_samples`: points of the
    dense output inside a step at which an interface force near its running peak is sampled.

    Returns {"peak_force_n": [per interface, model order], "energy": {"initial_j",
    "final_kinetic_j", "absorbed_couplers_j", "absorbed_car_bodies_j", "friction_j",
    "balance_error"}, "element_work_j": {"interface/element": J}, "wall_time_s", "nfev" (right-
    hand-side evaluations, including the commits' and the event searches'), "steps" (accepted
    steps), "restarts", "events" (located switches)}. Energies in J, forces in N.
    """
    start = time.perf_counter()
    sysm = System(model)
    stepper = {"RK45": RK45, "DOP853": DOP853}[method]
    e0 = sysm.initial_energy()
    atol_v = np.full(sysm.size, float(atol))
    atol_v[sysm.i_wr :] = rtol * max(e0, 1.0)

    y = sysm.initial_state()
    t = 0.0
    peaks = [0.0] * sysm.n_ifaces

    def track(forces: Sequence[float]) -> None:
        for i, f in enumerate(forces):
            if f > peaks[i]:
                peaks[i] = f

    # the state at t = 0 defines the initial regimes (a car pushed at once slides)
    _, y = sysm.commit(t, y)
    track(sysm.forces_at(t, y)[0])

    def new_solver(t0: float, y0: np.ndarray, first_step: float | None) -> Any:
        return stepper(sysm.rhs, t0, y0, t_end, rtol=rtol, atol=atol_v, max_step=max_step, first_step=first_step)

    solver = new_solver(t, y, None)
    steps = restarts = events = 0
    f_start = list(sysm.forces_at(t, y)[0])
    while solver.status == "running":
        t_old = solver.t
        message = solver.step()
        if solver.status == "failed":
            raise RuntimeError(f"integration failed at t = {solver.t} s: {message}")
        steps += 1
        t, y = solver.t, solver.y.copy()
        event, dist = sysm.is_event(y)
        if event:
            # locate the first switch in the step on its dense output (bisection) and end the
            # step just past it
            events += 1
            dense = solver.dense_output()
            lo, hi = t_old, t
            while hi - lo > event_tol:
                mid = 0.5 * (lo + hi)
                if sysm.is_event(dense(mid))[0]:
                    hi = mid
                else:
                    lo = mid
            if hi < t:
                t, y, dist = hi, dense(hi), None
        f_end = sysm.forces_at(t, y)[0]
        if peak_samples > 0:
            # a peak inside the step: sample the dense output where a force is near its peak
            near = [i for i in range(sysm.n_ifaces) if max(f_start[i], f_end[i]) >= (1.0 - 0.02) * peaks[i] and f_end[i] > 0.0]
            if near:
                dense = solver.dense_output()
                for k in range(1, peak_samples + 1):
                    y_k = dense(t_old + (t - t_old) * k / (peak_samples + 1))
                    for i in near:
                        peaks[i] = max(peaks[i], sysm.interface_force(i, y_k))
        track(f_end)
        changed, y = sysm.commit(t, y, dist)
        if changed or event:
            # the committed history changed the right-hand side at this very state (a tube
            # triggered, a bolt broke, a car stuck or started to slide): restart from here
            track(sysm.forces_at(t, y)[0])
            if t < t_end:
                restarts += 1
                solver = new_solver(t, y, min(solver.step_size, t_end - t))
        f_start = list(sysm.forces_at(t, y)[0]) if changed or event else f_end

    # ---- energy figures
    n = sysm.n
    yl = y.tolist()
    ke = sum(0.5 * m * v * v for m, v in zip(sysm.mass, yl[n : 2 * n]))
    w_if = sum(yl[sysm.i_wi : sysm.i_wf])
    w_fr = sum(yl[sysm.i_wf :])
    bodies = sum(e.work if not e.rate else yl[e.work_index] for e in sysm.elements if e.category == "car_body")
    work = {}
    for name, _, _, root in sysm.ifaces:
        for e in root.leaves():
            work[f"{name}/{e.name}"] = yl[e.work_index] if e.rate else e.work
    return {
        "peak_force_n": peaks,
        "energy": {
            "initial_j": e0,
            "final_kinetic_j": ke,
            "absorbed_couplers_j": w_if - bodies,
            "absorbed_car_bodies_j": bodies,
            "friction_j": w_fr,
            "balance_error": (e0 - ke - w_if - w_fr) / e0 if e0 > 0 else 0.0,
        },
        "element_work_j": work,
        "wall_time_s": time.perf_counter() - start,
        "nfev": sysm.nfev,
        "steps": steps,
        "restarts": restarts,
        "events": events,
    }


if __name__ == "__main__":  # pragma: no cover - manual run: python benchmarks/scipy_reference.py model.json 5
    import json
    import sys

    with open(sys.argv[1]) as fh:
        spec = json.load(fh)
    out = simulate_reference(spec, float(sys.argv[2]) if len(sys.argv) > 2 else 1.0)
    out.pop("element_work_j")
    print(json.dumps(out, indent=1))
