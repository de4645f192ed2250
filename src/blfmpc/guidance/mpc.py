"""Heading-error MPC, Eqs. (5)-(9).

Error system (Eq. 5, 9): eps = psi - psi_G, eps_dot = omega - omega_G = dw, discretised with
forward Euler at the control cycle T: eps(k+1) = eps(k) + T dw(k) (A~ = 1, B~ = T).
Prediction (Eq. 8): E = Y eps(k) + Xi Omega over p steps, Omega = the c moves; when c < p the
last move is held to the end of the horizon. Cost (Eq. 7): J = E' Q E + Omega' R Omega + beta kappa^2,
with the heading-error bound softened by the slack kappa (eps_min - kappa <= E <= eps_max + kappa,
0 <= kappa <= kappa_max) and hard bounds omega_min <= dw + omega_G(k) <= omega_max, omega_G
held over the horizon. The applied move is the first one (Eq. 6).

Structure:

- `CondensedQP` is the mathematics, built once from `MPCParams`: the prediction
  matrices, the Hessian, the constraint rows, and per state ``linear(eps0)`` (the linear term),
  ``bounds(eps0, omega_G)`` (the two sides of the rows) and ``accept(z, ...)`` (the check that
  turns a returned point into an `MPCStep`).
- A back-end is a plain class built from a ``CondensedQP`` with one method
  ``solve(eps0, omega_G) -> MPCStep``, registered by name in `SOLVERS` (``mpc.backend``):
  ``daqp`` (direct: dual active set, matrices set up once, per solve only f and the bounds
  change), ``clarabel`` (direct: Clarabel's own API with in-place ``update`` of q and b),
  ``cvxpy`` (readable reference: Parameters, DPP, Clarabel). Its ``errors`` attribute names the
  exceptions that mean "the solver failed on this problem"; only those become a failed step
  (a fallback in the controller), anything else is a bug and propagates.
- `HeadingMPC` is the one stateful object the controllers use:
  ``HeadingMPC(params).solve(eps0, omega_G) -> MPCStep``. With ``constrained=False`` the problem
  is the unconstrained least-squares one and the direct back-ends use its closed-form gain.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Optional

import numpy as np

from blfmpc.errors import ConfigError, require_bool, require_choice, require_nonnegative, require_positive
from blfmpc.guidance.jit import compiled_once

BACKENDS = ("daqp", "clarabel", "cvxpy")  # the built-in back-ends (SOLVERS holds every registered one)
_F64 = np.dtype(np.float64)
INF = 1e30  # marks an absent side of a constraint row (DAQP's convention for infinity)


def _fill(fw, f, eps0, lo, hi, nlo, c, n, p, w, e, omega_G):
    """`CondensedQP.linear` and `CondensedQP.bounds` in one pass over the buffers (``f``'s moves,
    ``lo``, ``hi``, ``nlo`` = -lo's state-dependent entries): each entry is the one IEEE operation
    the numpy form makes, so the bits are the same. Plain loops and floats only, so numba
    compiles it unchanged (`_compiled`)."""
    k = 2.0 * eps0
    u_w = w - omega_G
    l_w = -w - omega_G
    n_w = w + omega_G
    for i in range(c):
        f[i] = fw[i] * k
        hi[i] = u_w
        lo[i] = l_w
        nlo[i] = n_w
    u_e = e - eps0
    for i in range(n, n + p):
        hi[i] = u_e
    l_e = -e - eps0
    n_e = e + eps0
    for i in range(n + p, n + 2 * p):
        lo[i] = l_e
        nlo[i] = n_e


def _violation(r, b):
    """max_i (r_i - b_i), NaN as soon as a difference is NaN (what numpy's ``(r - b).max()``
    gives: the maximum does not depend on the order, and numpy's max propagates NaN). Plain
    loops and floats only, so numba compiles it unchanged (`_compiled`)."""
    m = -math.inf
    for i in range(r.shape[0]):
        d = r[i] - b[i]
        if d != d:
            return d
        if d > m:
            m = d
    return m


_COMPILED: dict = {}


def _compiled():
    """(`_fill`, `_violation`) compiled by numba (``nopython``, cached on disk), or None when
    numba is not installed (then `CondensedQP` uses its numpy forms; the same bits either way,
    tests/test_mpc_compiled.py)."""
    return compiled_once(_COMPILED, "qp", lambda jit: (jit(_fill), jit(_violation)))


@dataclass(frozen=True)
class MPCParams:
    """p: prediction horizon (steps); c: control horizon (steps, c <= p); T: control cycle (s);
    q, r: diagonal weights of Q = q I_p and R = r I_c (Section 4: 30 and 5); beta: slack weight;
    values come from conf/config.yaml (``blfmpc.pipeline.config.paper_params``);
    kappa_max: upper bound of the slack (Table 1 kappa = 10; None = unbounded);
    constrained: impose the bounds below (False gives the unconstrained MPC of Figs. 6a, 7a);
    eps_max: |eps| bound (rad); omega_max: |omega| bound (rad/s); backend: a name in
    `SOLVERS` (see module docstring); tol: feasibility tolerance used to accept a solve;
    solver_tol_gap: Clarabel's absolute and relative duality-gap tolerance and solver_tol_feas
    its feasibility tolerance (the ``clarabel`` and ``cvxpy`` back-ends; DAQP, an active-set
    method, ends on a vertex and keeps its own defaults)."""

    p: int
    c: int
    T: float
    q: float
    r: float
    beta: float
    kappa_max: Optional[float]
    constrained: bool
    eps_max: float
    omega_max: float
    backend: str
    tol: float
    solver_tol_gap: float
    solver_tol_feas: float

    def __post_init__(self) -> None:
        for key in ("p", "c"):
            val = getattr(self, key)
            if isinstance(val, bool) or not isinstance(val, (int, np.integer)) or val < 1:
                raise ConfigError(key, val, "must be an integer >= 1")
        if self.c > self.p:
            raise ConfigError("c", self.c, f"the control horizon must be <= the prediction horizon p = {self.p}")
        for key in ("T", "q", "r", "beta", "eps_max", "omega_max", "tol", "solver_tol_gap", "solver_tol_feas"):
            object.__setattr__(self, key, require_positive(key, getattr(self, key)))
        if self.kappa_max is not None:
            object.__setattr__(self, "kappa_max", require_nonnegative("kappa_max", self.kappa_max))
        require_choice("backend", self.backend, tuple(SOLVERS))
        require_bool("constrained", self.constrained)


@dataclass(frozen=True, eq=False)
class MPCStep:
    """Result of one solve: dw (rad/s) the first move, moves the whole Omega, slack kappa,
    status (``"optimal"`` or the solver's word for a failure), ok = status accepted.
    (``eq=False``: two steps compare by identity; field-wise ``==`` on the array would raise.)"""

    dw: float
    moves: np.ndarray
    slack: float
    status: str
    ok: bool


def prediction_matrices(p: int, c: int, T: float) -> tuple[np.ndarray, np.ndarray]:
    """Eq. (8): Y (p,) and Xi (p, c) with E = Y eps(k) + Xi Omega, A~ = 1, B~ = T; when c < p
    the last move is held, so Xi's last column counts T once per held step."""
    Y = np.ones(p)
    i = np.arange(p)[:, None]
    j = np.arange(c)[None, :]
    Xi = T * (j <= i).astype(float)
    Xi[:, c - 1] = T * np.maximum(0, np.arange(p) - (c - 1) + 1)
    return Y, Xi




class CondensedQP:
    """Eqs. (7)-(8) condensed into one QP in z = (Omega, kappa) (z = Omega when unconstrained):

        min 0.5 z' H z + f(eps0)' z   s.t.   lo(eps0, omega_G) <= A z <= hi(eps0, omega_G),

    H = 2 (Xi' Q Xi + R) and 2 beta, f = 2 Xi' Q Y eps0 (J minus its constant q p eps0^2);
    A = [I; Xi -1; Xi +1]: the first n rows are the simple bounds on (Omega, kappa), then
    E - kappa <= eps_max and E + kappa >= -eps_max with E = Y eps0 + Xi Omega. An infinite side is
    `INF`. Built once; ``lo0``/``hi0`` are the bounds with their state-dependent sides at 0
    (which sides are finite). `linear` and `bounds` write into buffers of this object
    and return them: the next call overwrites what the previous one returned."""

    def __init__(self, params: MPCParams):
        P = params
        self.params = P
        self.constrained = P.constrained
        self.n = P.c + (1 if P.constrained else 0)
        self.Y, self.Xi = prediction_matrices(P.p, P.c, P.T)
        Q = P.q * np.eye(P.p)
        R = P.r * np.eye(P.c)
        Hw = self.Xi.T @ Q @ self.Xi + R                 # Hessian of J in Omega, / 2
        self._fw = self.Xi.T @ Q @ self.Y                # gradient of J in Omega per unit eps0, / 2
        self.gain = -np.linalg.solve(Hw, self._fw)       # unconstrained Omega = gain * eps0
        self.H = np.zeros((self.n, self.n))
        self.H[:P.c, :P.c] = 2.0 * Hw
        if P.constrained:
            self.H[P.c, P.c] = 2.0 * P.beta
        self._f = np.zeros(self.n)
        self._f_moves = self._f[:P.c]   # a view: linear() writes the moves' part in place
        # scalars and index sets read at every solve
        self._c, self._tol, self._zshape = P.c, P.tol, (self.n,)
        self._omega_max, self._eps_max = P.omega_max, P.eps_max
        self._moves = slice(0, P.c)
        self._upper_rows = slice(self.n, self.n + P.p)       # E - kappa <= eps_max
        self._lower_rows = slice(self.n + P.p, self.n + 2 * P.p)  # E + kappa >= -eps_max
        self.A = self.lo0 = self.hi0 = None
        self._lo = self._hi = None
        if P.constrained:
            self.A, self.lo0, self.hi0 = self._rows()
            m = self.A.shape[0]
            # the acceptance check in one pass: [A; -A] z <= [hi; -lo]; hi is a view into that
            # right-hand side and bounds() keeps its lower half equal to -lo (negation is exact)
            self._A2 = np.ascontiguousarray(np.vstack([self.A, -self.A]))
            self._b2 = np.concatenate([self.hi0, -self.lo0])
            self._lo, self._hi, self._nlo = self.lo0.copy(), self._b2[:m], self._b2[m:]
            self._r2 = np.empty(2 * m)
        self._p = P.p
        self._fast = _compiled()   # the compiled _fill and _violation (None: the numpy forms)

    def __repr__(self) -> str:
        P = self.params
        return f"CondensedQP(p={P.p}, c={P.c}, n={self.n}, constrained={P.constrained})"

    def _rows(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """A and the bound templates lo0, hi0 (the sides that `bounds` sets are 0)."""
        P = self.params
        n, c, p = self.n, P.c, P.p
        A = np.zeros((n + 2 * p, n))
        A[:n, :n] = np.eye(n)
        A[n:n + p, :c] = self.Xi
        A[n:n + p, c] = -1.0
        A[n + p:, :c] = self.Xi
        A[n + p:, c] = 1.0
        hi = np.full(n + 2 * p, INF)
        lo = np.full(n + 2 * p, -INF)
        hi[:c] = lo[:c] = 0.0          # set per state by bounds()
        hi[n:n + p] = lo[n + p:] = 0.0
        lo[c] = 0.0                    # kappa >= 0
        if P.kappa_max is not None:
            hi[c] = P.kappa_max
        for arr in (A, lo, hi):
            arr.flags.writeable = False
        return A, lo, hi

    def linear(self, eps0: float) -> np.ndarray:
        """f = 2 Xi' Q Y eps0 (and 0 for kappa) for the heading error eps0 (rad)."""
        np.multiply(self._fw, 2.0 * eps0, out=self._f_moves)
        return self._f

    def bounds(self, eps0: float, omega_G: float) -> tuple[np.ndarray, np.ndarray]:
        """(lo, hi) for one state: omega_min - omega_G <= dw <= omega_max - omega_G (omega_G held
        over the horizon) and the heading-error rows shifted by Y eps0 (Y = ones)."""
        lo, hi, nlo = self._lo, self._hi, self._nlo
        w, e = self._omega_max, self._eps_max
        hi[self._moves] = w - omega_G
        lo[self._moves] = -w - omega_G
        nlo[self._moves] = w + omega_G       # = -lo exactly
        hi[self._upper_rows] = e - eps0
        lo[self._lower_rows] = -e - eps0
        nlo[self._lower_rows] = e + eps0     # = -lo exactly
        return lo, hi

    def prepare(self, eps0: float, omega_G: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(f, lo, hi) of `linear` and `bounds` for one state of the constrained QP, in one
        compiled pass (`_fill`, the same bits) when numba is installed."""
        fast = self._fast
        if fast is None:
            return self.linear(eps0), *self.bounds(eps0, omega_G)
        fast[0](self._fw, self._f, eps0, self._lo, self._hi, self._nlo, self._c, self.n, self._p,
                self._omega_max, self._eps_max, omega_G)
        return self._f, self._lo, self._hi

    def unconstrained(self, eps0: float) -> np.ndarray:
        """The unconstrained minimiser Omega = -(Xi' Q Xi + R)^-1 Xi' Q Y eps0."""
        return self.gain * eps0

    def failed(self, status: str) -> MPCStep:
        """The step reported for a failed solve: NaN moves, ok False."""
        return MPCStep(math.nan, np.full(self.params.c, np.nan), math.nan, status, False)

    def accept(self, z, status: str, omega_G: float,
               bounds: Optional[tuple[np.ndarray, np.ndarray]] = None) -> MPCStep:
        """Turn a back-end's point z and status into an `MPCStep`. Accepted only if the
        status is ``optimal``, z has n finite entries and meets every row of ``bounds`` (the
        (lo, hi) of this state, from `bounds`; None when unconstrained) to ``tol`` scaled by
        1 + |omega_G|; otherwise a failed step (status ``inaccurate`` when only the check fails)."""
        if type(z) is not np.ndarray or z.dtype is not _F64 or z.ndim != 1:   # (not the float64 singleton: converted)
            z = np.asarray(z, dtype=float).ravel()
        ok = status == "optimal" and z.shape == self._zshape
        if ok:
            if self.constrained:
                lo, hi = bounds
                if lo is self._lo and hi is self._hi:   # this object's buffers: the one-pass form
                    r = np.dot(self._A2, z, out=self._r2)
                    if self._fast is not None:
                        viol = self._fast[1](r, self._b2)          # = (r - b2).max(), NaN/inf if z is
                    else:
                        r -= self._b2
                        viol = float(r.max())                      # NaN/inf if z is
                else:
                    Az = self.A @ z
                    viol = float(np.maximum(Az - hi, lo - Az).max())  # NaN/inf if z is
            else:
                viol = 0.0 * float(z.sum())
            if not (math.isfinite(viol) and viol <= self._tol * (1.0 + abs(omega_G))):
                ok, status = False, "inaccurate"
        if not ok:
            return self.failed(status)
        c = self._c
        slack = float(z[c]) if self.constrained else 0.0
        return MPCStep(float(z[0]), z[:c], max(slack, 0.0), status, True)


# ----------------------------------------------------------------------------------------
# Back-ends
# ----------------------------------------------------------------------------------------
SOLVERS: dict[str, type] = {}


def register_backend(name: str):
    """Class decorator: make a back-end class selectable as ``mpc.backend = name``."""
    def deco(cls: type) -> type:
        cls.name = name
        SOLVERS[name] = cls
        return cls
    return deco


class Backend:
    """A solver of a `CondensedQP`: built once, ``solve(eps0, omega_G) -> MPCStep``.

    ``errors``: the exception types that mean the solver failed on this problem; HeadingMPC
    turns those (and only those) into a failed step with status ``error:<type>``. The base has
    numpy's `numpy.linalg.LinAlgError` (a numerically singular or non-convergent
    factorisation), a numerical failure rather than a bug; the built-in back-ends do not
    factorise with numpy per solve, a registered one may. ``uses_closed_form``: with
    ``constrained=False`` HeadingMPC uses the closed-form gain instead of this back-end."""

    name = ""
    errors: tuple[type[BaseException], ...] = (np.linalg.LinAlgError,)
    uses_closed_form = True

    def __init__(self, qp: CondensedQP):
        self.qp = qp

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.qp!r})"

    def solve(self, eps0: float, omega_G: float) -> MPCStep:  # pragma: no cover - interface
        raise NotImplementedError


class ClosedForm(Backend):
    """The unconstrained MPC: Omega = gain * eps0 (least squares, no solver)."""

    name = "closed_form"

    def __init__(self, qp: CondensedQP):
        super().__init__(qp)
        self._gain = qp.gain

    def solve(self, eps0: float, omega_G: float) -> MPCStep:
        z = self._gain * eps0  # qp.unconstrained(eps0), inlined: this is the whole solve
        return MPCStep(float(z[0]), z, 0.0, "optimal", True)


@register_backend("daqp")
class DAQPBackend(Backend):
    """DAQP (dual active set), set up once with H and the constraint rows; per solve only f and
    the bounds are updated. DAQP reports every failure of a solve as a negative exit flag
    (infeasible, cycling, unbounded, iteration limit, ...), which becomes the status
    ``daqp_exitflag_<flag>``; it raises only on malformed arguments (TypeError/ValueError from
    its argument conversion: a bug) or when solving a model whose set-up failed (RuntimeError),
    which is checked here at construction. So no exception of its own is a failed solve."""

    def __init__(self, qp: CondensedQP):
        import daqp

        super().__init__(qp)
        if not qp.constrained:
            raise ValueError("DAQPBackend needs the constrained QP (the unconstrained one is ClosedForm)")
        n = qp.n
        self.model = daqp.Model()
        # DAQP takes the first n entries of hi/lo as simple bounds and the rest as rows of A.
        # (copies: DAQP's memoryviews need writeable arrays; it copies the data in any case)
        flag, _ = self.model.setup(qp.H, np.zeros(n), np.array(qp.A[n:], order="C"), qp.hi0.copy(),
                                   qp.lo0.copy())
        if flag < 0:
            raise RuntimeError(f"DAQP could not set up the heading MPC's QP (exit flag {flag})")

    def solve(self, eps0: float, omega_G: float) -> MPCStep:
        qp = self.qp
        f, lo, hi = qp.prepare(eps0, omega_G)
        self.model.update(f=f, bupper=hi, blower=lo)
        x, _, flag, _ = self.model.solve()
        return qp.accept(x, "optimal" if flag == 1 else f"daqp_exitflag_{flag}", omega_G, (lo, hi))


@register_backend("clarabel")
class ClarabelBackend(Backend):
    """Clarabel's own API: A z + s = b, s >= 0 with only the finite sides of lo <= A z <= hi
    (a huge stand-in for an infinite bound wrecks Clarabel's scaling); the solver is built at the
    first solve (it equilibrates that data) and then updated in place (q, b). Clarabel reports
    numerical trouble as a status (NumericalError, InsufficientProgress, MaxIterations, ...),
    which becomes ``clarabel_<status>``; it raises a bare ``Exception`` only for malformed data
    (dimensions, types: a bug here) and pyo3's PanicException (a BaseException) for an
    internal panic, so no exception of its own is a failed solve."""

    def __init__(self, qp: CondensedQP):
        import clarabel
        from scipy import sparse

        super().__init__(qp)
        if not qp.constrained:
            raise ValueError("ClarabelBackend needs the constrained QP (the unconstrained one is ClosedForm)")
        P = qp.params
        self._upper = np.flatnonzero(qp.hi0 < INF)
        self._lower = np.flatnonzero(qp.lo0 > -INF)
        A = np.vstack([qp.A[self._upper], -qp.A[self._lower]])
        settings = clarabel.DefaultSettings()
        settings.verbose = False
        settings.presolve_enable = False  # required for in-place data updates
        settings.tol_gap_abs = settings.tol_gap_rel = P.solver_tol_gap
        settings.tol_feas = P.solver_tol_feas
        self._settings = settings
        self._P = sparse.csc_matrix(np.triu(qp.H))
        self._A = sparse.csc_matrix(A)
        self._cones = [clarabel.NonnegativeConeT(A.shape[0])]
        self._make = clarabel.DefaultSolver
        self.solver = None

    def solve(self, eps0: float, omega_G: float) -> MPCStep:
        qp = self.qp
        lo, hi = qp.bounds(eps0, omega_G)
        q = qp.linear(eps0)
        b = np.concatenate([hi[self._upper], -lo[self._lower]])
        if self.solver is None:
            self.solver = self._make(self._P, q, self._A, b, self._cones, self._settings)
        else:
            self.solver.update(q=q, b=b)
        sol = self.solver.solve()
        st = str(sol.status)
        status = "optimal" if st in ("Solved", "SolverStatus.Solved") else f"clarabel_{st}"
        return qp.accept(np.array(sol.x), status, omega_G, (lo, hi))


@register_backend("cvxpy")
class CvxpyBackend(Backend):
    """The readable reference: Eq. (7) written in cvxpy from Y and Xi (Parameters eps0 and the
    dw bounds, DPP), solved by Clarabel through cvxpy, also without constraints. cvxpy reports
    an infeasible or inaccurate solve as ``problem.status`` (``cvxpy_<status>``) and raises
    ``cvxpy.error.SolverError`` when the solver itself fails (e.g. Clarabel's NumericalError):
    that is a failed solve. DCPError/DPPError/ParameterError mean a modelling bug and propagate."""

    uses_closed_form = False

    def __init__(self, qp: CondensedQP):
        import cvxpy as cp

        super().__init__(qp)
        self.errors = Backend.errors + (cp.error.SolverError,)
        P = qp.params
        self._cp = cp
        self._om = om = cp.Variable(P.c, name="Omega")
        self._e0 = e0 = cp.Parameter(name="eps0")
        E = qp.Y * e0 + qp.Xi @ om
        cost = P.q * cp.sum_squares(E) + P.r * cp.sum_squares(om)
        cons = []
        self._lo = lo = cp.Parameter(name="dw_min")
        self._hi = hi = cp.Parameter(name="dw_max")
        self._kappa = None
        if P.constrained:
            self._kappa = kappa = cp.Variable(name="kappa")
            cost = cost + P.beta * cp.square(kappa)
            cons = [E <= P.eps_max + kappa, E >= -P.eps_max - kappa, om >= lo, om <= hi, kappa >= 0]
            if P.kappa_max is not None:
                cons.append(kappa <= P.kappa_max)
        self.problem = cp.Problem(cp.Minimize(cost), cons)
        if not self.problem.is_dpp():  # pragma: no cover - a modelling error, not a run-time state
            raise RuntimeError("the cvxpy heading MPC is not DPP")
        self._tols = {"tol_gap_abs": P.solver_tol_gap, "tol_gap_rel": P.solver_tol_gap,
                      "tol_feas": P.solver_tol_feas}

    def solve(self, eps0: float, omega_G: float) -> MPCStep:
        qp, cp, P = self.qp, self._cp, self.qp.params
        self._e0.value = float(eps0)
        self._lo.value, self._hi.value = -P.omega_max - omega_G, P.omega_max - omega_G
        self.problem.solve(solver=cp.CLARABEL, **self._tols)
        status = "optimal" if self.problem.status == cp.OPTIMAL else f"cvxpy_{self.problem.status}"
        bounds = qp.bounds(eps0, omega_G) if P.constrained else None  # the acceptance check's rows
        om = self._om.value
        if om is None:
            return qp.accept(np.full(qp.n, np.nan), status, omega_G, bounds)
        z = np.concatenate([om, [self._kappa.value]]) if P.constrained else om
        return qp.accept(z, status, omega_G, bounds)


# ----------------------------------------------------------------------------------------
# The controller's object
# ----------------------------------------------------------------------------------------
class HeadingMPC:
    """The one stateful object: built once, then ``solve(eps0, omega_G) -> MPCStep``.
    ``qp`` is its `CondensedQP`, ``backend`` the solver object (the closed form when
    unconstrained and the chosen back-end allows it). Compares by identity."""

    def __init__(self, params: MPCParams):
        self.params = params
        self.qp = CondensedQP(params)
        cls = SOLVERS[params.backend]
        self.backend = ClosedForm(self.qp) if not params.constrained and cls.uses_closed_form else cls(self.qp)
        self._errors = tuple(self.backend.errors)

    def __repr__(self) -> str:
        P = self.params
        return f"HeadingMPC(backend={P.backend!r}, p={P.p}, c={P.c}, constrained={P.constrained})"

    def solve(self, eps0: float, omega_G: float) -> MPCStep:
        """Solve Eq. (7) for the heading error eps0 (rad) and desired-heading rate omega_G
        (rad/s). A solver failure (a status, or one of the back-end's ``errors``) is reported
        by the step's status, never raised; any other exception is a bug and propagates."""
        if not (math.isfinite(eps0) and math.isfinite(omega_G)):
            return self.qp.failed("nonfinite_input")
        try:
            return self.backend.solve(eps0, omega_G)
        except self._errors as exc:
            return self.qp.failed(f"error:{type(exc).__name__}")
