r"""Linearly implicit (IMEX Runge-Kutta) gradient flow with exact constraints.

The flow X' = -dE/dX - sum_c mu_c dC_c/dX is split as X' = -A X + F(X) with
F = A X - dE/dX and A the linear part (linear.py: the constant-coefficient stabilized
operator, or the frozen Jacobian). Written for the increments dX_i = X_i - X_0 of a
tableau (tableaux.py), stage i solves

.. math::
    (I + \tau A)\, dX_i = \Delta t \sum_{j<i}\big[-A_{ij}\, G_j + (A_{ij} - H_{ij})\, A\, dX_j\big]
        - \tau \sum_c \mu_c\, (\partial C_c/\partial X)(X_{i-1}),\qquad \tau = \Delta t H_{ii}

with G_j = dE/dX(X_j); the identity sum_j A_ij = sum_j H_ij makes the large terms A X_0
cancel exactly, so no round-off grows with the stiffness. The multipliers mu (tension
lambda for the area, -p for the volume) are found by Newton's method so that every stage
holds the constraints to round-off. For RK111 this is

.. math::
    X_1 = X_0 - \Delta t\,(I + \Delta t A)^{-1}\Big[\frac{\delta E}{\delta X}
          + \lambda \frac{\delta A}{\delta X} - p \frac{\delta V}{\delta X}\Big](X_0),

a preconditioned gradient step that becomes a Newton step in the bulk as dt grows.
A step is accepted only if the energy did not increase (beyond the change -mu . dC the
constraints' correction forces on it: :func:`lagrangian_rise`), the constraints hold, and the
state is finite and bounded; otherwise the caller shrinks dt (adaptive.py).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..model import Evaluation, Model, kernels
from .linear import LINEAR_PARTS
from .tableaux import IMEXTableau

#: the projection stops below this relative constraint error (each step solves for the
#: absolute targets, so the error never accumulates)
ROUND_OFF = 1e-14


@dataclass
class StepResult:
    ok: bool
    state: np.ndarray
    evaluation: Evaluation | None
    multipliers: np.ndarray
    reason: str = ""
    newton_iterations: int = 0
    #: the projection converged within its budget (the adaptive dt grows only then)
    easy: bool = True
    #: the step's Newton decrement (:func:`newton_decrement`); NaN where the step is not a
    #: linearly implicit Euler step on the Hessian
    decrement: float = float("nan")


class IMEXStepper:
    """One generic stepper for every IMEX tableau."""

    def __init__(
        self,
        model: Model,
        tableau: IMEXTableau,
        linear: str = "jacobian",
        constraint_tolerance: float = 1e-9,
        energy_slack: float = 1e-12,
        max_newton: int = 12,
        factorization: str = "superlu",
    ):
        self.model = model
        self.tableau = tableau
        self.linear = LINEAR_PARTS[linear](model, factorization)
        self.constraint_tolerance = constraint_tolerance
        self.energy_slack = energy_slack
        self.max_newton = max_newton
        #: multipliers of each stage of the last accepted step (None before the first) and
        #: their rates d mu / dt over it (None before the second): with the chord
        #: projection the next step starts from mu + dt rate, one iteration fewer in smooth
        #: evolution (Newton starts from mu: its iteration count sets the adaptive dt)
        self.stage_multipliers: np.ndarray | None = None
        self.multiplier_rates: np.ndarray | None = None
        w = model.grid.cell_volumes.ravel()
        self._w = w[:1].copy() if np.all(w == w[0]) else w
        self._gmask = model.constraint_fields
        self._dmask = self._gmask if self.linear.field_diagonal else np.ones_like(self._gmask)
        self._dirs: np.ndarray | None = None
        self._scratch: np.ndarray | None = None  # the projection's constraint gradients
        self.chord = self.linear.field_diagonal
        #: the step is X1 - X0 = -dt (I + dt J)^-1 dL/dX(X0): its decrement is Newton's
        self.newton = tableau.stages == 1 and not self.linear.field_diagonal
        #: iterations per stage of an easy projection: Newton converges quadratically,
        #: the chord iteration linearly (~1e-3 per iteration)
        self.easy_iterations = 8 if self.chord else 4

    def _jacobian(self, grads: np.ndarray, dirs: np.ndarray) -> np.ndarray:
        """J_cd = <dC_c/dX, dirs_d>_w over the blocks where both can be nonzero."""
        n = len(grads)
        jac = np.empty((n, n))
        kernels.gram(grads.reshape(n, *self._gmask.shape[1:], -1),
                     dirs.reshape(n, *self._gmask.shape[1:], -1),
                     self._w, self._gmask, self._dmask, jac)
        return jac

    def _project(self, base: np.ndarray, dirs: np.ndarray, scale: float, mu: np.ndarray):
        """Solve C(base + scale mu . dirs) = targets for mu, in place on ``base``;
        returns (X, mu, iterations, error).

        Newton's method, J_cd = <dC_c/dX, scale dirs_d>_w. With a transform solve
        (``chord``) the passes over the grid dominate, so the Jacobian built at the first
        iterate (base plus the last multipliers, O(dt)-close to the answer) is kept and
        each further iteration costs one evaluation of the constraint values (a chord
        iteration, ~1e-3 contraction); it is rebuilt wherever an iteration gains less than
        10x. With the LU solve the gradients are cheap beside it and every iteration is a
        Newton step: its count (the adaptive dt's nonlinearity measure) stays small.
        """
        model = self.model
        x, d = base.reshape(len(base), -1), dirs.reshape(*self._gmask.shape, -1)
        kernels.accumulate(x, scale * mu, d, self._dmask)
        if self._scratch is None or self._scratch.shape != dirs.shape:
            self._scratch = np.zeros_like(dirs)
        err = previous = np.inf
        for it in range(self.max_newton + 1):
            fresh = it == 0 or not self.chord
            if fresh:
                values, grads = model.constraint_values_gradients(base, self._scratch)
            else:
                values = model.constraint_values(base)
            residual = values - model.targets
            err = float(np.max(np.abs(residual) / model.scales))
            if not np.isfinite(err) or err < ROUND_OFF or it == self.max_newton:
                break
            if fresh:
                jac = scale * self._jacobian(grads, dirs)
            elif err > 0.1 * previous:
                grads = model.constraint_values_gradients(base, self._scratch)[1]
                jac = scale * self._jacobian(grads, dirs)
            previous = err
            delta = np.linalg.lstsq(jac, -residual, rcond=1e-12)[0]
            mu = mu + delta
            kernels.accumulate(x, scale * delta, d, self._dmask)
        return base, mu, it, err

    def step(self, x0: np.ndarray, ev0: Evaluation, dt: float) -> StepResult:
        """Advance x0 by dt; ``ok`` False (with the reason) if the step must be rejected."""
        tab, model = self.tableau, self.model
        increments = [None]  # dX_0 = 0 never enters the sums
        gradients = [ev0.gradient]
        cgrads = ev0.constraint_gradients
        its = 0
        x, ev = x0, ev0
        lin = self.linear
        guesses = np.zeros((tab.stages, len(model.constraints)))
        if self.stage_multipliers is not None:
            guesses += self.stage_multipliers
        if self.multiplier_rates is not None and self.chord:
            guesses += dt * self.multiplier_rates
        lin.prepare(x0, guesses[-1])
        mus = np.empty_like(guesses)
        for i in range(1, tab.stages + 1):
            tau = dt * tab.implicit[i, i]
            solve = lin.solver(tau)
            terms = [(-dt * tab.explicit[i, 0], gradients[0])]  # never empty
            terms += [(-dt * tab.explicit[i, j], gradients[j]) for j in range(1, i)
                      if tab.explicit[i, j]]
            terms += [(dt * (tab.explicit[i, j] - tab.implicit[i, j]), lin.apply(increments[j]))
                      for j in range(1, i) if tab.explicit[i, j] != tab.implicit[i, j]]
            coefficients, arrays = zip(*terms, strict=True)
            base = solve(combine(np.array(coefficients), arrays))
            base += x0
            if self._dirs is None or self._dirs.shape != cgrads.shape:
                self._dirs = np.zeros_like(cgrads)  # the blocks outside _gmask stay zero
            dirs = self._dirs
            for g, d, fields in zip(cgrads, dirs, self._gmask, strict=True):
                solve(g, out=d, fields=fields)
            x, mu, n, err = self._project(base, dirs, -tau, guesses[i - 1])
            its += n
            if not np.isfinite(kernels.max_abs(x.reshape(-1))):
                return StepResult(False, x0, None, mu, "the state became NaN or inf", its)
            if err > self.constraint_tolerance:
                return StepResult(
                    False, x0, None, mu, f"constraint error {err:.2e} after projection", its
                )
            mus[i - 1] = mu
            ev = model.evaluate(x)
            if i < tab.stages:
                increments.append(x - x0)
                gradients.append(ev.gradient)
                cgrads = ev.constraint_gradients
        if not np.isfinite(ev.energy):
            return StepResult(False, x0, None, mu, "the energy became NaN or inf", its)
        if kernels.max_abs(x[0].reshape(-1)) > 2.0:
            return StepResult(False, x0, None, mu, "phi left [-2, 2] (blow-up)", its)
        rise = lagrangian_rise(ev0, ev, mu)
        if rise > self.energy_slack * max(abs(ev0.energy), 1.0):
            return StepResult(
                False, x0, None, mu, f"energy rose by {ev.energy - ev0.energy:.3e} "
                f"({rise:.3e} beyond the constraints' change)", its,
            )  # fmt: skip
        if self.stage_multipliers is not None:
            self.multiplier_rates = (mus - self.stage_multipliers) / dt
        self.stage_multipliers = mus
        decrement = newton_decrement(model, ev0, x - x0, mu) if self.newton else float("nan")
        return StepResult(True, x, ev, mu, "", its, its <= self.easy_iterations * tab.stages,
                          decrement)


def newton_decrement(model: Model, ev0: Evaluation, increment: np.ndarray,
                     mu: np.ndarray) -> float:
    r"""The energy decrease a step predicts to first order, -<dL/dX(X0), X1 - X0>_w,
    L = E + sum_c mu_c C_c with the step's multipliers and <.,.>_w the cell-volume
    weighted inner product of the flow.

    For the linearly implicit Euler step on the Hessian J of L,
    X1 - X0 = -tau (I + tau J)^{-1} g with g = dL/dX(X0), it is

    .. math::
        d(\tau) = \langle g, (J + I/\tau)^{-1} g \rangle_w
                = \sum_i \frac{g_i^2}{\lambda_i + 1/\tau}

    over the eigenmodes of J (on the constraints' tangent space): the Newton decrement
    of the quadratic model regularized by 1/tau (twice the energy its minimizer gains;
    -> G J^-1 G, twice the energy left, as tau grows). Unlike the L2 rate sum_i g_i^2
    it weights each mode by 1/lambda_i, so the round-off noise of the stiff modes
    (lambda ~ k eps / h^4), which floors the L2 rate on fine grids, drops out.
    """
    w = model.grid.cell_volumes
    g = ev0.gradient + np.tensordot(np.asarray(mu, float), ev0.constraint_gradients, 1)
    return float(-np.sum(w * (g * increment).sum(axis=0)))


def lagrangian_rise(ev0: Evaluation, ev: Evaluation, mu: np.ndarray) -> float:
    """The rise of L = E + sum_c mu_c C_c over a step: the energy change less the part
    -mu . dC that the projection's correction of the constraints (each within the
    constraint tolerance of its target, so dC is at most twice that) forces on it. On
    the constraint manifold dE = -mu . dC to first order, so near an equilibrium, where
    the flow's own decrease dt |G_proj|^2 falls to round-off, a step that merely moves
    the constraints by 1e-10 of their scale changes E by |mu| 1e-10 scale, far above the
    1e-12 |E| slack: comparing E alone rejected such steps forever (jump study S4 at
    eps 0.045: 13 rejections of a 2.2e-8 rise at a relative rate of 2.6e-8)."""
    dc = np.asarray(ev.constraints, float) - np.asarray(ev0.constraints, float)
    return float(ev.energy - ev0.energy + np.dot(np.asarray(mu, float), dc))


def combine(coefficients: np.ndarray, arrays) -> np.ndarray:
    """sum_c coefficients[c] arrays[c], in one fused pass (np.tensordot copies); ``arrays``
    stacked, or a sequence (stacked here, except a single array: no copy)."""
    if len(arrays) == 1:
        return np.multiply(arrays[0], coefficients[0])
    arrays = np.asarray(arrays)
    out = np.empty(arrays.shape[1:])
    kernels.combine(np.asarray(coefficients, dtype=float),
                    np.ascontiguousarray(arrays).reshape(len(arrays), -1), out.reshape(-1))
    return out


def equilibrium_multipliers(model: Model, ev: Evaluation,
                            unit: float = 1.0) -> tuple[np.ndarray, float, float]:
    """Least-squares multipliers of dE + sum mu dC = 0, the dissipation and the residual.

    G_proj = dE + sum_c mu_c dC_c with mu minimizing ||G_proj|| is the projection of the
    energy gradient on the tangent space of the constraints, so the constrained L2 flow
    dissipates dE/dt = -||G_proj||^2 (returned as the dissipation rate, stepper-free).
    At an equilibrium G_proj vanishes and mu are the tension lambda (area) and -p
    (volume) of eq. 9. Returns (mu, ||G_proj / unit||^2, ||G_proj|| / ||dE||); ``unit``
    (e.g. the bending modulus) keeps the square from underflowing for tiny moduli.
    """
    w = np.sqrt(model.grid.cell_volumes).ravel()
    g = (ev.gradient.reshape(ev.gradient.shape[0], -1) * w).ravel()
    c = np.stack([(cg.reshape(cg.shape[0], -1) * w).ravel() for cg in ev.constraint_gradients], 1)
    mu = np.linalg.lstsq(c, -g, rcond=None)[0]
    proj = (g + c @ mu) / unit
    norm2 = float(proj @ proj)
    return mu, norm2, float(np.sqrt(norm2) / max(np.linalg.norm(g / unit), 1e-300))
