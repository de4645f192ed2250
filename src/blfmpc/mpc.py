"""Heading-error MPC, Eqs. (5)-(9).

Error system (Eq. 5, 9): eps = psi - psi_G, eps_dot = omega - omega_G = dw, discretised with
forward Euler at the control cycle T: eps(k+1) = eps(k) + T dw(k) (A~ = 1, B~ = T).
Prediction (Eq. 8): E = Y eps(k) + Xi Omega over p steps, Omega = the c moves; when c < p the
last move is held to the end of the horizon. Cost (Eq. 7): J = E' Q E + Omega' R Omega + beta kappa^2,
with the heading-error bound softened by the slack kappa (eps_min - kappa <= E <= eps_max + kappa,
0 <= kappa <= kappa_max) and hard bounds omega_min <= dw + omega_G(k) <= omega_max, omega_G
held over the horizon. The applied move is the first one (Eq. 6).

Back-ends, all solving the same condensed QP in z = (Omega, kappa):
``cvxpy`` (readable reference: Parameters, DPP, Clarabel), ``daqp`` (direct: dual active set,
matrices set up once, per solve only f and the bounds change), ``clarabel`` (direct: Clarabel's
own API with in-place ``update`` of q and b). With ``constrained=False`` the problem is the
unconstrained least-squares one and the direct back-ends use its closed-form gain.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Optional

import numpy as np

from .errors import ConfigError, require_choice, require_nonnegative, require_positive

BACKENDS = ("daqp", "clarabel", "cvxpy")
INF = 1e30  # marks an absent side of a constraint row (DAQP's convention for infinity)


@dataclass(frozen=True)
class MPCParams:
    """p: prediction horizon (steps); c: control horizon (steps, c <= p); T: control cycle (s);
    q, r: diagonal weights of Q = q I_p and R = r I_c (Section 4: 30 and 5); beta: slack weight;
    values come from conf/config.yaml (``blfmpc.config.paper_params``);
    kappa_max: upper bound of the slack (Table 1 kappa = 10; None = unbounded);
    constrained: impose the bounds below (False gives the unconstrained MPC of Figs. 6a, 7a);
    eps_max: |eps| bound (rad); omega_max: |omega| bound (rad/s); backend: see module docstring;
    tol: feasibility tolerance used to accept a solve."""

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

    def __post_init__(self) -> None:
        for key in ("p", "c"):
            val = getattr(self, key)
            if isinstance(val, bool) or not isinstance(val, (int, np.integer)) or val < 1:
                raise ConfigError(key, val, "must be an integer >= 1")
        if self.c > self.p:
            raise ConfigError("c", self.c, f"the control horizon must be <= the prediction horizon p = {self.p}")
        for key in ("T", "q", "r", "beta", "eps_max", "omega_max", "tol"):
            object.__setattr__(self, key, require_positive(key, getattr(self, key)))
        if self.kappa_max is not None:
            object.__setattr__(self, "kappa_max", require_nonnegative("kappa_max", self.kappa_max))
        require_choice("backend", self.backend, BACKENDS)


@dataclass(frozen=True)
class MPCStep:
    """Result of one solve: dw (rad/s) the first move, moves the whole Omega, slack kappa,
    status (``"optimal"`` or the solver's word for a failure), ok = status accepted."""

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


@dataclass
class HeadingMPC:
    """The one stateful object: built once, then ``solve(eps0, omega_G) -> MPCStep``."""

    params: MPCParams
    Y: np.ndarray = field(init=False, repr=False)
    Xi: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        P = self.params
        self.Y, self.Xi = prediction_matrices(P.p, P.c, P.T)
        Q = P.q * np.eye(P.p)
        R = P.r * np.eye(P.c)
        self._Hw = self.Xi.T @ Q @ self.Xi + R           # Hessian of J in Omega, / 2
        self._fw = self.Xi.T @ Q @ self.Y                # gradient of J in Omega per unit eps0, / 2
        self._gain = -np.linalg.solve(self._Hw, self._fw)  # unconstrained Omega = gain * eps0
        self._nz = P.c + (1 if P.constrained else 0)
        self._f = np.zeros(self._nz)
        if P.constrained:
            self._A, self._bu, self._bl = self._constraints()
        self._solve = {"daqp": self._setup_daqp, "clarabel": self._setup_clarabel,
                       "cvxpy": self._setup_cvxpy}[P.backend]()

    # -- the condensed QP, shared by the direct back-ends ------------------------------
    def _hessian(self) -> np.ndarray:
        """H of 0.5 z' H z + f' z, z = (Omega, kappa): 2 (Xi' Q Xi + R) and 2 beta."""
        P = self.params
        H = np.zeros((self._nz, self._nz))
        H[:P.c, :P.c] = 2.0 * self._Hw
        if P.constrained:
            H[P.c, P.c] = 2.0 * P.beta
        return H

    def _linear(self, eps0: float) -> np.ndarray:
        """f = 2 Xi' Q Y eps0 (and 0 for kappa), written into a reused buffer."""
        self._f[:self.params.c] = (2.0 * eps0) * self._fw
        return self._f

    def _constraints(self):
        """bl <= A z <= bu with A = [I; Xi -1; Xi +1]: the first nz rows are the simple bounds on
        (Omega, kappa), then E - kappa <= eps_max and E + kappa >= -eps_max (E = Y eps0 + Xi Omega).
        An infinite side is INF; :meth:`_fill` writes the per-solve parts of bu and bl."""
        P = self.params
        n, c, p = self._nz, P.c, P.p
        A = np.zeros((n + 2 * p, n))
        A[:n, :n] = np.eye(n)
        A[n:n + p, :c] = self.Xi
        A[n:n + p, c] = -1.0
        A[n + p:, :c] = self.Xi
        A[n + p:, c] = 1.0
        bu = np.full(n + 2 * p, INF)
        bl = np.full(n + 2 * p, -INF)
        bu[:c] = bl[:c] = 0.0          # finite sides that _fill sets at every solve
        bu[n:n + p] = bl[n + p:] = 0.0
        bl[c] = 0.0
        if P.kappa_max is not None:
            bu[c] = P.kappa_max
        return A, bu, bl

    def _fill(self, eps0: float, omega_G: float) -> None:
        """Bounds of one solve: omega_min - omega_G <= dw <= omega_max - omega_G (omega_G held
        over the horizon) and the heading-error rows shifted by Y eps0."""
        P = self.params
        c, p, n = P.c, P.p, self._nz
        self._bu[:c] = P.omega_max - omega_G
        self._bl[:c] = -P.omega_max - omega_G
        self._bu[n:n + p] = P.eps_max - eps0       # Y = ones
        self._bl[n + p:] = -P.eps_max - eps0

    def _accept(self, z, status: str, omega_G: float) -> MPCStep:
        """Accept a returned point only if it is finite and satisfies every row of bl <= A z <= bu
        to the tolerance (scaled by 1 + |omega_G|); otherwise report ``inaccurate``."""
        P = self.params
        z = np.asarray(z, dtype=float).ravel()
        ok = status == "optimal" and z.shape == (self._nz,)
        if ok:
            if P.constrained:
                Az = self._A @ z
                viol = float(np.maximum(Az - self._bu, self._bl - Az).max())  # NaN/inf if z is
            else:
                viol = 0.0 * float(z.sum())
            if not (math.isfinite(viol) and viol <= P.tol * (1.0 + abs(omega_G))):
                ok, status = False, "inaccurate"
        if not ok:
            return MPCStep(math.nan, np.full(P.c, np.nan), math.nan, status, False)
        slack = float(z[P.c]) if P.constrained else 0.0
        return MPCStep(float(z[0]), z[:P.c], max(slack, 0.0), status, True)

    def solve(self, eps0: float, omega_G: float) -> MPCStep:
        """Solve Eq. (7) for the heading error eps0 (rad) and desired-heading rate omega_G
        (rad/s); never raises on a solver failure: the status says what happened."""
        if not (math.isfinite(eps0) and math.isfinite(omega_G)):
            return MPCStep(math.nan, np.full(self.params.c, np.nan), math.nan, "nonfinite_input", False)
        if not self.params.constrained and self.params.backend != "cvxpy":
            z = self._gain * eps0
            return MPCStep(float(z[0]), z, 0.0, "optimal", True)
        try:
            return self._solve(eps0, omega_G)
        except Exception as exc:  # a solver raising is a failed solve, reported by status
            return MPCStep(math.nan, np.full(self.params.c, np.nan), math.nan,
                           f"error:{type(exc).__name__}", False)

    # -- DAQP ------------------------------------------------------------------------
    def _setup_daqp(self):
        import daqp

        if not self.params.constrained:
            return None
        n = self._nz
        model = daqp.Model()
        # DAQP takes the first n entries of bu/bl as simple bounds and the rest as rows of A.
        model.setup(self._hessian(), np.zeros(n), np.ascontiguousarray(self._A[n:]), self._bu, self._bl)

        def solve(eps0: float, omega_G: float) -> MPCStep:
            self._fill(eps0, omega_G)
            model.update(f=self._linear(eps0), bupper=self._bu, blower=self._bl)
            x, _, flag, _ = model.solve()
            return self._accept(x, "optimal" if flag == 1 else f"daqp_exitflag_{flag}", omega_G)

        return solve

    # -- Clarabel (direct) -------------------------------------------------------------
    def _setup_clarabel(self):
        import clarabel
        from scipy import sparse

        if not self.params.constrained:
            return None
        # A z <= b as A z + s = b, s >= 0, keeping only the finite sides of bl <= A z <= bu
        # (a huge stand-in for an infinite bound wrecks Clarabel's scaling).
        upper = np.flatnonzero(self._bu < INF)
        lower = np.flatnonzero(self._bl > -INF)
        A = np.vstack([self._A[upper], -self._A[lower]])
        settings = clarabel.DefaultSettings()
        settings.verbose = False
        settings.presolve_enable = False  # required for in-place data updates
        settings.tol_gap_abs = settings.tol_gap_rel = 1e-12
        settings.tol_feas = 1e-10
        Pm = sparse.csc_matrix(np.triu(self._hessian()))
        Am = sparse.csc_matrix(A)
        cones = [clarabel.NonnegativeConeT(A.shape[0])]
        state = {"solver": None}

        def solve(eps0: float, omega_G: float) -> MPCStep:
            self._fill(eps0, omega_G)
            q = self._linear(eps0)
            b = np.concatenate([self._bu[upper], -self._bl[lower]])
            if state["solver"] is None:
                state["solver"] = clarabel.DefaultSolver(Pm, q, Am, b, cones, settings)
            else:
                state["solver"].update(q=q, b=b)
            sol = state["solver"].solve()
            st = str(sol.status)
            status = "optimal" if st in ("Solved", "SolverStatus.Solved") else f"clarabel_{st}"
            return self._accept(np.array(sol.x), status, omega_G)

        return solve

    # -- cvxpy reference ---------------------------------------------------------------
    def _setup_cvxpy(self):
        import cvxpy as cp

        P = self.params
        om = cp.Variable(P.c, name="Omega")
        e0 = cp.Parameter(name="eps0")
        E = self.Y * e0 + self.Xi @ om
        cost = P.q * cp.sum_squares(E) + P.r * cp.sum_squares(om)
        cons = []
        lo = cp.Parameter(name="dw_min")
        hi = cp.Parameter(name="dw_max")
        if P.constrained:
            kappa = cp.Variable(name="kappa")
            cost = cost + P.beta * cp.square(kappa)
            cons = [E <= P.eps_max + kappa, E >= -P.eps_max - kappa, om >= lo, om <= hi, kappa >= 0]
            if P.kappa_max is not None:
                cons.append(kappa <= P.kappa_max)
        prob = cp.Problem(cp.Minimize(cost), cons)
        if not prob.is_dpp():  # pragma: no cover - a modelling error, not a run-time state
            raise RuntimeError("the cvxpy heading MPC is not DPP")

        def solve(eps0: float, omega_G: float) -> MPCStep:
            e0.value = float(eps0)
            lo.value, hi.value = -P.omega_max - omega_G, P.omega_max - omega_G
            prob.solve(solver=cp.CLARABEL, tol_gap_abs=1e-12, tol_gap_rel=1e-12, tol_feas=1e-10)
            status = "optimal" if prob.status == cp.OPTIMAL else f"cvxpy_{prob.status}"
            if P.constrained:
                self._fill(eps0, omega_G)  # the acceptance check uses the shared constraint rows
            if om.value is None:
                return self._accept(np.full(self._nz, np.nan), status, omega_G)
            z = np.concatenate([om.value, [kappa.value]]) if P.constrained else om.value
            return self._accept(z, status, omega_G)

        return solve
