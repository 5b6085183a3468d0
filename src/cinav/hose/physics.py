"""The default physics of the hose-transport rig: three SR1 robots and a 2 m hose on a floor.

Thesis 4.2.1 and 4.3.1: "A hose of 2 meters long has to be transported in straight line by three
robots. The robots are attached to the hose with a rotating coupling which allows them to freely
rotate below the hose"; the hose is "an electrical cable of 1 cm. of diameter"; the robots are SR1
robots (appendix C.1.2, table C.4) driven by two HS-422 servos, with a CMPS03 compass that "is quite
sensitive to the magnetic fields that abound in laboratory environments" (4.3.1).

The thesis gives no physical model (the rig was real), so this module is our decision. One step:
yaw servos; implicit bending; then, per active-set pass, velocity projection, friction, position
projection and a check of the servos' and wheels' force limits (usually one pass).

* The hose is a planar chain of ``n_nodes`` point masses whose segment lengths are held exactly by
  a constraint projection (a Newton "fast projection" on the manifold of exact lengths, one
  tridiagonal solve per iteration), after an implicit step of the bending energy
  ``EI / (2 l^3) * sum |x[k-1] - 2 x[k] + x[k+1]|^2`` (which, for fixed segment lengths ``l``,
  is ``EI / (2 l) * sum phi_k^2`` for small turning angles ``phi_k``). Both are implicit, so the
  step is stable at any ``dt`` that the robots' servos allow (tested at 2-10 ms).
* Floor friction is Coulomb friction on each hose node, applied implicitly: a node whose trial
  speed is below ``mu g dt`` sticks, otherwise it loses ``mu g dt`` of speed (``mu`` the static
  coefficient for a node at rest, the sliding one otherwise). This is the usual regularisation of
  the Coulomb law for a time-stepping scheme; a hose left alone comes to rest in finite time. The
  trial velocities are first projected onto ``d/dt |x[k+1] - x[k]| = 0`` (one more tridiagonal
  solve), so that a force the segments hold (a bend pushing a node along its segment) does not
  count against friction; without that step a bent hose next to a robot creeps for ever.
* Each robot is a finite-mass differential-drive body. Its hose node sits at its centre (the
  bearing: a position constraint, no torque, so the hose never turns a robot). Its servos follow a
  first-order response (time constant ``servo_time_constant_s``) towards the (forward speed, yaw
  rate) setpoint, with each wheel's force limited (``wheel_force_max_n``); its wheels do not slip
  sideways unless the lateral force exceeds ``lateral_friction * m g``. The servos are solved with
  the hose: a robot first moves as its servo wants (its node is kinematic in the constraint
  projection); where the force that needs exceeds a limit, that direction is freed and driven by
  the limiting force instead, and the projection is redone (an active-set step, started from the
  previous step's set; a freed direction is held again once its motion passes the setpoint). So
  a taut hose drags a robot whose wheels cannot hold it, and stalls one whose wheels can; the
  attachment force is the constraint force the hose puts on the robot's node.
* The robots' bodies push the cable lying on the floor (``robot_hose_contact``): after each
  step a hose node inside a robot's footprint (grown by the cable's radius) is moved out across
  the nearest side, and the segment lengths are projected again with the robots held. The
  cable within ``bearing_clear_arc_m`` of a bearing rides up to it over the robot and is
  exempt. Without this a robot drives over its own slack as if the 1 cm cable were not there:
  the cable then lies under the robot and across itself at the bearing, the crossings the
  episodes counted as loops at the middle and rear robots. The cable's push on
  the robot (floor friction of a few nodes, ~0.03 N each) is left out.
* The compasses read the true heading plus a smooth position-dependent bias field (a sum of a few
  plane waves, a few degrees to ``compass_bias_max_deg``) and small Gaussian noise, all drawn from
  the simulator's seeded generator.
"""

from __future__ import annotations

import numbers
from dataclasses import dataclass, fields

import numpy as np
from scipy.linalg import lapack

from cinav._checks import check_random_state
from cinav.config import Config
from cinav.errors import ConfigError, InputError
from cinav.hose.state import HoseState

__all__ = ["HoseSimulator", "PhysicsParams", "wheel_limited_setpoints"]

_GRAVITY = 9.81
_dgtsv = lapack.dgtsv


@dataclass(frozen=True)
class PhysicsParams(Config):
    """Physical constants of the simulated rig (SI units).

    Attributes
    ----------
    dt : float
        Integration step (s); stable from 2 ms to 10 ms.
    hose_mass_per_m : float
        Linear mass of the 1 cm electric cable (kg/m).
    hose_bending_stiffness : float
        Bending stiffness ``EI`` of the cable (N m^2). The thesis's hose is "an electrical cable
        of 1 cm. of diameter" (4.3.1) and gives no stiffness; our estimate, for a flexible
        three-core mains cable of that diameter (H05VV-F 3G2.5: 1 cm outer diameter, three
        2.5 mm^2 class-5 cores of ~50 copper wires of 0.25 mm each, about 0.15 kg/m):

        * the PVC insulation and sheath as a solid 1 cm rod less the three cores:
          ``I = pi r^4 / 4 = 4.9e-10 m^4`` less ``2e-11`` for the cores, times a plasticised
          PVC's Young's modulus of 8-25 MPa (Shore 80-90 A): ``EI = 3.8e-3 to 1.2e-2``;
        * the copper, its ~150 wires bending each about its own axis (stranded wires slide on
          each other): ``150 * 117 GPa * pi (0.25 mm)^4 / 64 = 3.4e-3``;
        * sum: ``7e-3 to 1.5e-2``, of which we take ``1e-2`` (E = 15 MPa). A rubber sheath
          (E = 3-8 MPa) would give ``5e-3 to 7e-3``.

        A check one can do with a cable in hand (Peirce's cantilever test): the bending length
        ``(EI / (rho_l g))^(1/3)`` is 19 cm at 1e-2 N m^2 — a 1 cm cable held out flat droops
        clearly over 20-30 cm — but 7 cm at the earlier default 5e-4, a shoelace-like cable
        closer to 5 mm in diameter (``EI`` scales as ``r^4``).
    hose_friction : float
        Coulomb (sliding) friction coefficient hose/floor (dimensionless).
    hose_static_friction : float
        Static friction coefficient hose/floor (dimensionless): a node slower than
        ``stick_speed`` needs this much force to start sliding again. Without it a bent hose
        relaxing its bending against friction would creep for ever, its speed decaying
        exponentially (the implicit bending step damps it).
    stick_speed : float
        Speed (m/s) below which a node counts as resting for static friction.
    hose_damping_s : float
        Stiffness-proportional (Rayleigh) damping time of the bending (s).
    robot_mass_kg : float
        Mass of one SR1 robot with its six AA cells and the bearing (kg).
    wheel_track_m : float
        Distance between the two driven wheels (m).
    wheel_force_max_n : float
        Largest traction force one wheel can give (N): the HS-422's torque (3.3 kg cm, table C.4)
        over the 3.6 cm wheel radius, derated for speed and limited by the tyre's grip.
    wheel_speed_max : float
        Largest wheel speed (m/s): setpoints are clipped wheel by wheel.
    lateral_friction : float
        Sideways friction coefficient of the wheels (dimensionless): above ``mu m g`` the robot
        slides sideways.
    servo_time_constant_s : float
        First-order response time of the servos to a new setpoint (s).
    compass_bias_max_deg : float
        Largest magnitude of the magnetic disturbance field (degrees).
    compass_bias_wavelength_m : float
        Typical wavelength of the disturbance field (m).
    compass_noise_deg : float
        Standard deviation of the compass's reading noise (degrees).
    projection_tol : float
        Largest allowed segment length error after a step, relative to the segment length.
    projection_max_iter : int
        Newton iterations of one constraint projection at most.
    robot_hose_contact : bool
        Whether the robots' bodies push the hose lying on the floor (default; see the module
        docstring). ``False`` is the model without it, where a robot drives over its hose.
    bearing_clear_arc_m : float
        Hose within this arc length of a bearing rides on the robot (up to the bearing on top
        of it) and is not pushed; the task's ``StartLimits.exempt_arc_m`` is the same 12 cm:
        from a bearing 10 cm above the floor at the centre of a 15 cm robot the cable reaches
        the floor beyond the body after about ``hypot(0.075, 0.10) = 0.125`` m.
    large_angle_bending : bool
        Whether a node's bending moment grows without bound as its turning angle ``phi``
        approaches a fold (default), or follows the quadratic energy of the module docstring
        alone (``False``, the first physics). The quadratic energy
        ``EI / (2 l^3) |x[k-1] - 2 x[k] + x[k+1]|^2 = (EI / l) (1 - cos phi)`` has the moment
        ``(EI / l) sin phi``, right for small angles but *falling* beyond 90° and zero at a
        fold: a cable pushed end-on (a robot driving into its slack) snaps into an accordion of
        ±160° turns from one 5 cm segment to the next, which a 1 cm cable cannot do. With it on,
        each node's stiffness is reweighted by ``1 / cos^2(phi / 2)`` (from the turning angle
        at the start of the step, lagged; the step stays implicit and banded), which gives the
        moment ``(2 EI / l) tan(phi / 2) = EI * kappa`` with ``kappa = 2 tan(phi / 2) / l``, the
        discrete curvature of discrete elastic rods (Bergou et al., SIGGRAPH 2008): the same as
        before for small angles (``EI phi / l``), and unbounded at a fold. Measured: 100 random
        starts (benchmark seed 0) with no hose loop 89 % → 99 %. Still weak: the robot–hose
        contact is a position projection with no force limit, so a robot cruising into the
        slack ahead of it can still push a few nodes into a zig-zag of 120-140° turns (a real
        robot would stall or the cable would buckle sideways in one arc); it no longer
        crosses itself.
    max_bending_weight : float
        Cap of that weight (400: turning angles up to about 174°) to keep the implicit system
        well conditioned.
    """

    dt: float = 0.005
    hose_mass_per_m: float = 0.15
    hose_bending_stiffness: float = 1e-2
    hose_friction: float = 0.35
    hose_static_friction: float = 0.45
    stick_speed: float = 1e-3
    hose_damping_s: float = 0.02
    robot_mass_kg: float = 0.65
    wheel_track_m: float = 0.12
    wheel_force_max_n: float = 1.5
    wheel_speed_max: float = 0.2
    lateral_friction: float = 0.8
    servo_time_constant_s: float = 0.05
    compass_bias_max_deg: float = 8.0
    compass_bias_wavelength_m: float = 2.0
    compass_noise_deg: float = 0.5
    projection_tol: float = 1e-6
    projection_max_iter: int = 8
    robot_hose_contact: bool = True
    bearing_clear_arc_m: float = 0.12
    large_angle_bending: bool = True
    max_bending_weight: float = 400.0

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if f.name in ("robot_hose_contact", "large_angle_bending"):
                if not isinstance(value, bool):
                    raise ConfigError(f"{f.name}: expected a bool, got {value!r}")
                continue
            if f.name == "projection_max_iter":
                if isinstance(value, bool) or not isinstance(value, numbers.Integral) or value < 1:
                    raise ConfigError(f"projection_max_iter: expected an int >= 1, got {value!r}")
                continue
            if isinstance(value, bool) or not isinstance(value, numbers.Real):
                raise ConfigError(f"{f.name}: expected a real number, got {value!r}")
            allow_zero = f.name in (
                "hose_bending_stiffness",
                "hose_friction",
                "hose_static_friction",
                "stick_speed",
                "hose_damping_s",
                "lateral_friction",
                "compass_bias_max_deg",
                "compass_noise_deg",
                "bearing_clear_arc_m",
            )
            v = float(value)
            if not np.isfinite(v) or v < 0 or (v == 0 and not allow_zero):
                bound = ">= 0" if allow_zero else "> 0"
                raise ConfigError(f"{f.name}: expected a finite number {bound}, got {value!r}")
        if self.hose_static_friction < self.hose_friction:
            raise ConfigError(
                f"hose_static_friction: expected >= hose_friction ({self.hose_friction!r}), "
                f"got {self.hose_static_friction!r}"
            )
        if self.max_bending_weight < 1.0:
            raise ConfigError(
                f"max_bending_weight: expected a weight >= 1, got {self.max_bending_weight!r}"
            )
        if self.dt > 0.02:
            raise ConfigError(f"dt: expected a step of at most 0.02 s, got {self.dt!r}")


def _wrap(angle: np.ndarray | float) -> np.ndarray | float:
    return (np.asarray(angle) + np.pi) % (2.0 * np.pi) - np.pi


class HoseSimulator:
    """The robots-and-hose physics, stepped at ``params.dt``.

    Parameters
    ----------
    state : HoseState
        Starting state. The hose nodes are first projected onto exact segment lengths (with the
        robots held), and each robot's position is taken from its attachment node, so a state
        whose robots lie more than 1 cm from their nodes is refused. The hose starts at rest; the
        robots start with ``state.robot_velocity``.
    params : PhysicsParams, optional
        Physical constants; the defaults describe the thesis's rig.
    random_state : None, int or numpy.random.Generator
        Seeds the compass disturbance field and the compass noise.

    Notes
    -----
    See the module docstring for the model (our decision: the thesis gives none).
    """

    def __init__(
        self,
        state: HoseState,
        params: PhysicsParams | None = None,
        *,
        random_state=None,
        backend: str = "auto",
    ) -> None:
        if backend not in ("auto", "numpy", "numba"):
            raise ConfigError(f"backend: expected 'auto', 'numpy' or 'numba', got {backend!r}")
        if backend == "numba" and not HAVE_NUMBA:
            raise ConfigError("backend 'numba' needs numba: pip install 'cinav[fast]'")
        self.backend = (
            "numba" if backend == "numba" or (backend == "auto" and HAVE_NUMBA) else ("numpy")
        )
        if params is None:
            params = PhysicsParams()
        if not isinstance(params, PhysicsParams):
            raise ConfigError(f"params: expected a PhysicsParams, got {type(params).__name__}")
        if not isinstance(state, HoseState):
            raise InputError(f"state: expected a HoseState, got {type(state).__name__}")
        geom = state.geometry
        n = geom.n_nodes
        hose = np.array(state.hose, dtype=np.float64)
        robots = np.array(state.robots, dtype=np.float64)
        rvel = np.array(state.robot_velocity, dtype=np.float64)
        if hose.shape != (n, 2) or not np.isfinite(hose).all():
            raise InputError(
                f"state.hose: expected finite values of shape ({n}, 2), got {hose.shape}"
            )
        if robots.shape != (3, 3) or not np.isfinite(robots).all():
            raise InputError(
                f"state.robots: expected finite values of shape (3, 3), got {robots.shape}"
            )
        if rvel.shape != (3, 2) or not np.isfinite(rvel).all():
            raise InputError(
                f"state.robot_velocity: expected finite values of shape (3, 2), got {rvel.shape}"
            )
        self._attach = np.array(geom.attach_nodes)
        gap = np.hypot(*(robots[:, :2] - hose[self._attach]).T).max()
        if gap > 0.01:
            raise InputError(
                f"state: robot centres must lie on their hose nodes {geom.attach_nodes} "
                f"(the bearings), got a gap of {gap:.4f} m"
            )
        self.params = params
        self.geometry = geom
        self._rng = check_random_state(random_state)
        self._l = geom.segment_length_m
        self._t = float(state.t)
        dt = params.dt

        # masses: uniform hose nodes; a robot node carries the robot too
        self._m_node = params.hose_mass_per_m * geom.hose_length_m / n
        self._m_robot = params.robot_mass_kg + self._m_node
        self._inertia = params.robot_mass_kg * (geom.robot_length_m**2 + geom.robot_width_m**2) / 12
        w = np.full(n, 1.0 / self._m_node)
        self._w_hose = w

        # implicit bending: (M + (dt^2 + dt c) K) v' = M v - dt K x, K = k D2^T D2 (pentadiagonal)
        self._kb = params.hose_bending_stiffness / self._l**3
        masses = np.full(n, self._m_node)
        masses[self._attach] = self._m_robot
        self._masses = masses
        d2 = np.zeros((n - 2, n))
        idx = np.arange(n - 2)
        d2[idx, idx] = 1.0
        d2[idx, idx + 1] = -2.0
        d2[idx, idx + 2] = 1.0
        k = self._kb * (d2.T @ d2)
        a = np.diag(masses) + (dt * dt + dt * params.hose_damping_s) * k
        ab = np.zeros((3, n))
        for off in range(3):
            ab[2 - off, off:] = np.diagonal(a, off)
        cb, info = lapack.dpbtrf(ab, lower=0)
        if info != 0:  # pragma: no cover - the matrix is SPD by construction
            raise ConfigError("params: the bending system is not positive definite")
        self._bend_factor = cb
        self._bend_scale = (dt * dt + dt * params.hose_damping_s) * self._kb

        # compass disturbance: a few plane waves, scaled so that the largest value is the maximum
        n_waves = 4
        kdir = self._rng.uniform(0.0, 2.0 * np.pi, n_waves)
        wavelength = params.compass_bias_wavelength_m * self._rng.uniform(0.6, 1.6, n_waves)
        wavenumber = 2.0 * np.pi / wavelength
        self._bias_k = wavenumber[:, None] * np.stack([np.cos(kdir), np.sin(kdir)], 1)
        self._bias_phase = self._rng.uniform(0.0, 2.0 * np.pi, n_waves)
        amp = self._rng.uniform(0.5, 1.0, n_waves)
        self._bias_amp = np.deg2rad(params.compass_bias_max_deg) * amp / amp.sum()

        # state
        self._theta = robots[:, 2].copy()
        self._omega = rvel[:, 1].copy()
        x = hose.copy()
        x[self._attach] = robots[:, :2]
        wxx, wxy, wyy = self._inverse_masses(np.zeros(3, bool), np.zeros(3, bool), self._theta)
        qx, qy, _, _, err = self._project(x[:, 0], x[:, 1], wxx, wxy, wyy, max_iter=100)
        x = np.column_stack([qx, qy])
        if err > 1e-6:
            raise InputError(
                "state: no hose of exact segment lengths joins the robots where they are "
                f"(relative length error {err:.2g} left): robots too far apart along the hose"
            )
        self._x = x
        v = np.zeros((n, 2))
        v[self._attach] = rvel[:, :1] * np.stack([np.cos(self._theta), np.sin(self._theta)], 1)
        self._v = v
        self._force = np.zeros(3)
        arc = np.arange(n) * self._l
        near = (
            np.abs(arc[:, None] - arc[self._attach][None, :]) <= params.bearing_clear_arc_m + 1e-9
        )
        self._on_floor = ~near.any(axis=1)  # nodes the robots' bodies push
        self._half = (
            0.5 * geom.robot_length_m + 0.5 * geom.hose_diameter_m,
            0.5 * geom.robot_width_m + 0.5 * geom.hose_diameter_m,
        )
        self._w_fixed = self._inverse_masses(np.zeros(3), np.zeros(3), np.zeros(3))
        # active set: -1, 0 or +1 per robot (the sign of the limiting force; 0 = holding)
        self._sat_f = np.zeros(3)
        self._sat_l = np.zeros(3)
        # the compiled step's constants, in _nb_step's order
        self._nb_consts = np.array([
            dt, params.servo_time_constant_s, params.wheel_force_max_n, params.wheel_track_m,
            params.lateral_friction, params.stick_speed, params.hose_static_friction,
            params.hose_friction, _GRAVITY, self._inertia, self._m_robot, self._kb,
            self._bend_scale, params.max_bending_weight, self._l,
            params.projection_tol * self._l, self._half[0], self._half[1],
        ], dtype=np.float64)  # fmt: skip
        self._nb_flags = np.array(
            [params.projection_max_iter, params.large_angle_bending, params.robot_hose_contact],
            dtype=np.int64,
        )
        self._nb_attach = self._attach.astype(np.int64)
        self._nb_w_fixed = np.ascontiguousarray(np.stack(self._w_fixed))
        # the stiffness's Cholesky factor in dpbtrf's band layout, for _nb_pbtrs
        self._nb_bend_factor = np.ascontiguousarray(self._bend_factor, dtype=np.float64)

    # ------------------------------------------------------------------ public
    @property
    def state(self) -> HoseState:
        """A copy of the current state."""
        e = np.stack([np.cos(self._theta), np.sin(self._theta)], 1)
        vf = np.sum(self._v[self._attach] * e, axis=1)
        robots = np.column_stack([self._x[self._attach], _wrap(self._theta)])
        return HoseState(
            t=self._t,
            robots=robots,
            hose=self._x.copy(),
            robot_velocity=np.column_stack([vf, self._omega]),
            attachment_force=self._force.copy(),
            geometry=self.geometry,
        )

    @property
    def hose_velocity(self) -> np.ndarray:
        """Velocities (m/s) of the hose nodes, shape (n_nodes, 2)."""
        return self._v.copy()

    def step(self, setpoints: np.ndarray, n_steps: int = 1) -> HoseState:
        """Advance ``n_steps * dt`` seconds with the robots' servos tracking ``setpoints``.

        Parameters
        ----------
        setpoints : array_like, shape (3, 2)
            Forward speed (m/s) and yaw rate (rad/s) for robots 0, 1, 2. Each wheel's speed
            ``v -+ omega b / 2`` is clipped to ``params.wheel_speed_max``.
        n_steps : int
            Number of integration steps.

        Returns
        -------
        HoseState
            The state after the last step.
        """
        v_set, w_set = wheel_limited_setpoints(setpoints, n_steps, self.params)
        step = self._step_compiled if self.backend == "numba" else self._step_once
        for _ in range(int(n_steps)):
            step(v_set, w_set)
        return self.state

    def compass(self, i: int) -> float:
        """Robot ``i``'s compass reading (rad, in [-pi, pi)): heading + disturbance + noise."""
        if isinstance(i, bool) or not isinstance(i, numbers.Integral) or not 0 <= i < 3:
            raise InputError(f"i: expected a robot index 0, 1 or 2, got {i!r}")
        noise = self._rng.normal(0.0, np.deg2rad(self.params.compass_noise_deg))
        return float(_wrap(self._theta[i] + self.compass_bias(self._x[self._attach[i]]) + noise))

    def compass_bias(self, xy: np.ndarray) -> np.ndarray | float:
        """The magnetic disturbance (rad) at floor point(s) ``xy`` (..., 2), without noise."""
        p = np.asarray(xy, dtype=np.float64)
        phase = p @ self._bias_k.T + self._bias_phase
        out = np.sin(phase) @ self._bias_amp
        return float(out) if np.ndim(out) == 0 else out

    # ----------------------------------------------------------------- private
    def _inverse_masses(self, sat_f, sat_l, theta):
        """Inverse-mass tensors (xx, xy, yy) of the nodes; a robot is free only where saturated."""
        wxx = self._w_hose.copy()
        wxy = np.zeros_like(wxx)
        wyy = self._w_hose.copy()
        c, s = np.cos(theta), np.sin(theta)
        wf = sat_f / self._m_robot
        wl = sat_l / self._m_robot
        a = self._attach
        wxx[a] = wf * c * c + wl * s * s
        wxy[a] = (wf - wl) * c * s
        wyy[a] = wf * s * s + wl * c * c
        return wxx, wxy, wyy

    def _project(self, px, py, wxx, wxy, wyy, max_iter=None):
        """Newton projection of nodes ``(px, py)`` onto exact segment lengths.

        Weighted by the inverse masses. Returns the projected coordinates, ``J^T lambda`` summed
        over the iterations (``-g / dt^2`` is the constraint force on each node) and the largest
        relative length error left.
        """
        rest = self._l
        tol = self.params.projection_tol * rest
        px = px.copy()
        py = py.copy()
        n = px.shape[0]
        gtx = np.zeros(n)
        gty = np.zeros(n)
        gx = np.empty(n)
        gy = np.empty(n)
        wxx0, wxx1 = wxx[:-1], wxx[1:]
        wxy0, wxy1 = wxy[:-1], wxy[1:]
        wyy0, wyy1 = wyy[:-1], wyy[1:]
        err = np.inf
        for _ in range(max_iter or self.params.projection_max_iter):
            dx = px[1:] - px[:-1]
            dy = py[1:] - py[:-1]
            dist = np.sqrt(dx * dx + dy * dy)
            c = dist - rest
            err = np.abs(c).max()
            if err < tol:
                break
            ux = dx / dist
            uy = dy / dist
            # W_k u_k (this end) and W_{k+1} u_k (next end) for every segment k
            ax = wxx0 * ux + wxy0 * uy
            ay = wxy0 * ux + wyy0 * uy
            diag = ux * (ax + wxx1 * ux + wxy1 * uy) + uy * (ay + wxy1 * ux + wyy1 * uy)
            off = -(ux[:-1] * ax[1:] + uy[:-1] * ay[1:])
            _, _, _, lam, info = _dgtsv(off, diag, off, c)
            if info != 0:  # pragma: no cover - singular only for a hose folded flat
                break
            lx = lam * ux
            ly = lam * uy
            gx[0] = 0.0
            gx[1:] = lx
            gx[:-1] -= lx
            gy[0] = 0.0
            gy[1:] = ly
            gy[:-1] -= ly
            px -= wxx * gx + wxy * gy
            py -= wxy * gx + wyy * gy
            gtx += gx
            gty += gy
        return px, py, gtx, gty, err / rest

    @staticmethod
    def _velocity_project(vx, vy, ux, uy, wxx, wxy, wyy):
        """Mass-weighted projection of ``(vx, vy)`` onto ``u_k . (v[k+1] - v[k]) = 0``.

        Returns the velocities and ``J^T lambda`` (``-g / dt`` is the constraint force).
        """
        ax = wxx[:-1] * ux + wxy[:-1] * uy
        ay = wxy[:-1] * ux + wyy[:-1] * uy
        bx = wxx[1:] * ux + wxy[1:] * uy
        by = wxy[1:] * ux + wyy[1:] * uy
        diag = ux * (ax + bx) + uy * (ay + by)
        off = -(ux[:-1] * ax[1:] + uy[:-1] * ay[1:])
        rate = ux * (vx[1:] - vx[:-1]) + uy * (vy[1:] - vy[:-1])
        _, _, _, lam, info = _dgtsv(off, diag, off, rate)
        n = vx.shape[0]
        gx = np.zeros(n)
        gy = np.zeros(n)
        if info != 0:  # pragma: no cover - singular only for a hose folded flat
            return vx, vy, gx, gy
        lx = lam * ux
        ly = lam * uy
        gx[1:] = lx
        gx[:-1] -= lx
        gy[1:] = ly
        gy[:-1] -= ly
        return vx - (wxx * gx + wxy * gy), vy - (wxy * gx + wyy * gy), gx, gy

    def _step_once(self, v_set: np.ndarray, w_set: np.ndarray) -> None:
        p = self.params
        dt = p.dt
        a = self._attach
        m = self._m_robot
        alpha = min(1.0, dt / p.servo_time_constant_s)

        # yaw: no torque from the hose (free bearing), wheel-force-limited servo
        tau_lim = p.wheel_force_max_n * p.wheel_track_m
        w0 = self._omega
        tau = np.clip(self._inertia * alpha * (w_set - w0) / dt, -tau_lim, tau_lim)
        omega = w0 + tau * (dt / self._inertia)
        theta = self._theta + omega * dt
        # both wheels share the force limit: what the turn uses is lost to the forward push
        f_lim = 2.0 * p.wheel_force_max_n - np.abs(tau) * (2.0 / p.wheel_track_m)
        lat_lim = p.lateral_friction * m * _GRAVITY
        c, s = np.cos(theta), np.sin(theta)
        v = self._v
        vrx, vry = v[a, 0], v[a, 1]
        vf_old = vrx * c + vry * s
        vl_old = vry * c - vrx * s
        vf_des = vf_old + alpha * (v_set - vf_old)

        # hose: implicit bending; Coulomb friction comes after the velocity projection below
        x = self._x
        px, py = x[:, 0], x[:, 1]
        d2 = x[:-2] - 2.0 * x[1:-1] + x[2:]
        if p.large_angle_bending:
            # weights at the step's midpoint predicted from the current velocities (a second
            # pass at the corrected midpoint changed robots and hose by < 0.1 mm in 15 s)
            weight, factor = self._bending_weights(x + (0.5 * dt) * v)
            v1 = self._bend_solve(x, v, d2 * weight[:, None], factor)
        else:
            v1 = self._bend_solve(x, v, d2, self._bend_factor)
        v1x, v1y = v1[:, 0], v1[:, 1]
        resting = v[:, 0] * v[:, 0] + v[:, 1] * v[:, 1] < p.stick_speed**2
        dv = np.where(resting, p.hose_static_friction, p.hose_friction) * (_GRAVITY * dt)
        dv[a] = 0.0  # the robots' wheels carry them: their friction is in the servo model
        dx = px[1:] - px[:-1]
        dy = py[1:] - py[:-1]
        dist = np.sqrt(dx * dx + dy * dy)
        ux, uy = dx / dist, dy / dist
        cc, cs, ss = c * c, c * s, s * s
        wxx = self._w_hose.copy()
        wxy = np.zeros_like(wxx)
        wyy = self._w_hose.copy()

        # robots: active set on the servo and the wheels' grip, started from the last step's set.
        # One direction changes per pass, the worst first: when the hose is taut between two
        # kinematic robots every force is huge, and freeing the first usually settles the rest.
        sat_f, sat_l = self._sat_f, self._sat_l
        inv_dt2 = 1.0 / (dt * dt)
        for _ in range(8):
            free_f = sat_f != 0
            free_l = sat_l != 0
            vf = np.where(free_f, vf_old + (dt / m) * f_lim * sat_f, vf_des)
            vl = np.where(free_l, vl_old + (dt / m) * lat_lim * sat_l, 0.0)
            vpx = v1x.copy()
            vpy = v1y.copy()
            vpx[a] = vf * c - vl * s
            vpy[a] = vf * s + vl * c
            wf = free_f / m
            wl = free_l / m
            wxx[a] = wf * cc + wl * ss
            wxy[a] = (wf - wl) * cs
            wyy[a] = wf * ss + wl * cc
            # friction acts on what the segments let the nodes do: first the velocities are made
            # to keep the lengths (so a force the segments hold does not count against friction),
            # then each node sticks or loses mu g dt of speed, then the positions are projected
            vpx, vpy, gvx, gvy = self._velocity_project(vpx, vpy, ux, uy, wxx, wxy, wyy)
            speed = np.sqrt(vpx * vpx + vpy * vpy)
            keep = np.maximum(0.0, 1.0 - dv / np.maximum(speed, 1e-300))
            qx, qy, gx, gy, _ = self._project(
                px + dt * (vpx * keep), py + dt * (vpy * keep), wxx, wxy, wyy
            )
            fx = -(gvx[a] / dt + gx[a] * inv_dt2)
            fy = -(gvy[a] / dt + gy[a] * inv_dt2)
            # forces the wheels must give to hold their setpoint (free directions) ...
            req_f = m * (vf_des - vf_old) / dt - (fx * c + fy * s)
            req_l = -m * vl_old / dt - (fy * c - fx * s)
            over_f = np.where(free_f, 0.0, np.abs(req_f) / f_lim - 1.0)
            over_l = np.where(free_l, 0.0, np.abs(req_l) / lat_lim - 1.0)
            wf_i, wl_i = int(np.argmax(over_f)), int(np.argmax(over_l))
            if max(over_f[wf_i], over_l[wl_i]) > 0.0:
                if over_f[wf_i] >= over_l[wl_i]:
                    sat_f = sat_f.copy()
                    sat_f[wf_i] = np.sign(req_f[wf_i])
                else:
                    sat_l = sat_l.copy()
                    sat_l[wl_i] = np.sign(req_l[wl_i])
                continue
            # ... and saturated directions whose motion has passed what the limit fought for
            nvx = (qx[a] - px[a]) / dt
            nvy = (qy[a] - py[a]) / dt
            back_f = np.where(free_f, -sat_f * (vf_des - (nvx * c + nvy * s)), 0.0)
            back_l = np.where(free_l, sat_l * (nvy * c - nvx * s), 0.0)
            bf_i, bl_i = int(np.argmax(back_f)), int(np.argmax(back_l))
            if max(back_f[bf_i], back_l[bl_i]) <= 1e-9:
                break
            if back_f[bf_i] >= back_l[bl_i]:
                sat_f = sat_f.copy()
                sat_f[bf_i] = 0.0
            else:
                sat_l = sat_l.copy()
                sat_l[bl_i] = 0.0
        self._sat_f, self._sat_l = sat_f, sat_l

        if p.robot_hose_contact:
            qx, qy = self._contact(qx, qy, theta)
        x_new = np.column_stack([qx, qy])
        self._v = (x_new - x) / dt
        self._x = x_new
        self._theta = theta
        self._omega = omega
        self._force = np.sqrt(fx * fx + fy * fy)
        self._t += dt

    def _step_compiled(self, v_set: np.ndarray, w_set: np.ndarray) -> None:
        """:meth:`_step_once` as one numba call (``_nb_step``)."""
        x, v, theta, omega, sat_f, sat_l, force = _nb_step(
            self._x, self._v, self._theta, self._omega, self._sat_f, self._sat_l,
            np.ascontiguousarray(v_set, dtype=np.float64),
            np.ascontiguousarray(w_set, dtype=np.float64), self._nb_attach, self._masses,
            self._w_hose, self._on_floor, self._nb_w_fixed, self._nb_bend_factor,
            self._nb_consts, self._nb_flags,
        )  # fmt: skip
        self._x, self._v, self._theta, self._omega = x, v, theta, omega
        self._sat_f, self._sat_l, self._force = sat_f, sat_l, force
        self._t += self.params.dt

    def _bend_solve(self, x, v, d2, factor):
        """Velocities after the implicit bending step, ``d2`` the (weighted) second differences."""
        kx = np.zeros_like(x)
        kx[:-2] += d2
        kx[1:-1] -= 2.0 * d2
        kx[2:] += d2
        rhs = self._masses[:, None] * v - (self.params.dt * self._kb) * kx
        v1, _ = lapack.dpbtrs(factor, rhs, lower=0)
        return v1

    def _bending_weights(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Per-node stiffness weights ``1 / cos^2(phi / 2)`` and the banded Cholesky factor.

        ``phi`` is each interior node's turning angle; ``cos^2(phi / 2) = (1 + cos phi) / 2``
        with ``cos phi`` the dot product of the unit tangents around it (see
        ``PhysicsParams.large_angle_bending``).
        """
        t = np.diff(x, axis=0)
        t /= np.sqrt((t * t).sum(axis=1))[:, None]
        cos_phi = (t[:-1] * t[1:]).sum(axis=1)
        cap = self.params.max_bending_weight
        weight = np.minimum(2.0 / np.maximum(1.0 + cos_phi, 2.0 / cap), cap)
        n = x.shape[0]
        sw = self._bend_scale * weight
        ab = np.zeros((3, n))
        ab[2] = self._masses
        ab[2, :-2] += sw
        ab[2, 1:-1] += 4.0 * sw
        ab[2, 2:] += sw
        ab[1, 1:-1] -= 2.0 * sw  # (j, j + 1), stored at column j + 1
        ab[1, 2:] -= 2.0 * sw  # (j + 1, j + 2)
        ab[0, 2:] += sw  # (j, j + 2), stored at column j + 2
        cb, info = lapack.dpbtrf(ab, lower=0)
        if info != 0:  # pragma: no cover - SPD by construction (positive weights)
            raise RuntimeError("hose bending system not positive definite")
        return weight, cb

    def _contact(self, qx, qy, theta, passes: int = 2):
        """Push the floor hose out of the robots' footprints, then restore the lengths.

        A node inside a robot's footprint (grown by the hose's radius) moves out across the
        nearest side; the robots are held (the hose's push on them, a few hundredths of a
        newton of floor friction per node, is left out). The length projection after it may
        pull a node back in a little; ``passes`` rounds of both, and the next step goes on.
        """
        a = self._attach
        hl, hw = self._half
        c, s = np.cos(theta), np.sin(theta)
        floor = self._on_floor
        wxx, wxy, wyy = self._w_fixed
        for _ in range(passes):
            rx = qx[floor][:, None] - qx[a][None, :]
            ry = qy[floor][:, None] - qy[a][None, :]
            fwd = rx * c + ry * s
            lat = ry * c - rx * s
            pen_f = hl - np.abs(fwd)
            pen_l = hw - np.abs(lat)
            inside = (pen_f > 0) & (pen_l > 0)
            if not inside.any():
                break
            along = pen_f <= pen_l  # out through the front or back face, else a side
            df = np.where(inside & along, np.sign(fwd) * pen_f, 0.0)
            dl = np.where(inside & ~along, np.sign(lat) * pen_l, 0.0)
            dx = (df * c - dl * s).sum(axis=1)
            dy = (df * s + dl * c).sum(axis=1)
            qx = qx.copy()
            qy = qy.copy()
            qx[floor] += dx
            qy[floor] += dy
            qx, qy, _, _, _ = self._project(qx, qy, wxx, wxy, wyy)
        return qx, qy


def wheel_limited_setpoints(
    setpoints: object, n_steps: object, params: PhysicsParams
) -> tuple[np.ndarray, np.ndarray]:
    """Checked ``(forward speed, yaw rate)`` setpoints after each wheel's speed limit.

    Shared by both physics. Raises :class:`InputError` unless ``setpoints`` is a finite
    (3, 2) array and ``n_steps`` an int ≥ 0.
    """
    sp = np.asarray(setpoints, dtype=np.float64) if _is_numeric(setpoints) else None
    if sp is None or sp.shape != (3, 2) or not np.isfinite(sp).all():
        shape = getattr(sp, "shape", None)
        raise InputError(f"setpoints: expected finite values of shape (3, 2), got {shape}")
    if isinstance(n_steps, bool) or not isinstance(n_steps, numbers.Integral) or n_steps < 0:
        raise InputError(f"n_steps: expected an int >= 0, got {n_steps!r}")
    half = 0.5 * params.wheel_track_m
    vmax = params.wheel_speed_max
    right = np.clip(sp[:, 0] + sp[:, 1] * half, -vmax, vmax)
    left = np.clip(sp[:, 0] - sp[:, 1] * half, -vmax, vmax)
    return 0.5 * (right + left), (right - left) / (2.0 * half)


def _is_numeric(value: object) -> bool:
    try:
        arr = np.asarray(value)
    except Exception:
        return False
    return arr.dtype.kind in "biuf"


# ---------------------------------------------------------------- compiled step (numba)
#
# The same step as HoseSimulator._step_once, one compiled call per step instead of ~400 numpy
# calls on 41-element arrays. Every array expression is written as a loop in the numpy code's
# order of operations; the tridiagonal solves follow LAPACK's dgtsv (reference algorithm, with
# its row interchanges) and the banded Cholesky factor and solve LAPACK's dpbtf2 / dpbtrs, so
# the two paths agree to rounding (tests/test_hose_physics_twins.py).

try:  # numba is an optional extra
    from cinav._numba import njit as _njit

    HAVE_NUMBA = True
except ImportError:  # pragma: no cover - exercised when the extra is absent
    HAVE_NUMBA = False

if HAVE_NUMBA:

    @_njit(cache=True)
    def _nb_gtsv(dl0, d0, du0, b0):  # pragma: no cover - compiled
        """dgtsv for one right-hand side: returns (x, info); the inputs are not changed."""
        n = d0.shape[0]
        dl = dl0.copy()
        d = d0.copy()
        du = du0.copy()
        b = b0.copy()
        dl2 = np.zeros(max(n - 2, 0))
        for i in range(n - 1):
            if abs(d[i]) >= abs(dl[i]):
                if d[i] == 0.0:
                    return b, i + 1
                fact = dl[i] / d[i]
                d[i + 1] -= fact * du[i]
                b[i + 1] -= fact * b[i]
                if i < n - 2:
                    dl2[i] = 0.0
            else:
                fact = d[i] / dl[i]
                d[i] = dl[i]
                temp = d[i + 1]
                d[i + 1] = du[i] - fact * temp
                if i < n - 2:
                    dl2[i] = du[i + 1]
                    du[i + 1] = -fact * dl2[i]
                du[i] = temp
                temp = b[i]
                b[i] = b[i + 1]
                b[i + 1] = temp - fact * b[i + 1]
        if d[n - 1] == 0.0:
            return b, n
        b[n - 1] = b[n - 1] / d[n - 1]
        if n > 1:
            b[n - 2] = (b[n - 2] - du[n - 2] * b[n - 1]) / d[n - 2]
        for i in range(n - 3, -1, -1):
            b[i] = (b[i] - du[i] * b[i + 1] - dl2[i] * b[i + 2]) / d[i]
        return b, 0

    @_njit(cache=True)
    def _nb_pbtrf(ab):  # pragma: no cover - compiled
        """dpbtf2, upper, kd = 2, in place on the (3, n) band; returns info."""
        n = ab.shape[1]
        for j in range(n):
            ajj = ab[2, j]
            if ajj <= 0.0:
                return j + 1
            ajj = np.sqrt(ajj)
            ab[2, j] = ajj
            kn = min(2, n - 1 - j)
            if kn > 0:
                r = 1.0 / ajj
                for p in range(kn):
                    ab[1 - p, j + 1 + p] *= r
                # dsyr: trailing kn × kn block -= u uᵀ (upper part)
                for q in range(kn):
                    uq = ab[1 - q, j + 1 + q]
                    if uq != 0.0:
                        temp = -uq
                        for p in range(q + 1):
                            ab[2 + p - q, j + 1 + q] += ab[1 - p, j + 1 + p] * temp
        return 0

    @_njit(cache=True)
    def _nb_pbtrs(cb, rhs):  # pragma: no cover - compiled
        """dpbtrs, upper, kd = 2: solve UᵀU x = rhs (n, 2) with the factor ``cb``."""
        n = cb.shape[1]
        out = rhs.copy()
        for col in range(out.shape[1]):
            # Uᵀ y = b (dtbsv upper, transposed)
            for j in range(n):
                temp = out[j, col]
                for i in range(max(0, j - 2), j):
                    temp -= cb[2 + i - j, j] * out[i, col]
                out[j, col] = temp / cb[2, j]
            # U x = y (dtbsv upper, no transpose)
            for j in range(n - 1, -1, -1):
                if out[j, col] != 0.0:
                    out[j, col] = out[j, col] / cb[2, j]
                    temp = out[j, col]
                    for i in range(max(0, j - 2), j):
                        out[i, col] -= temp * cb[2 + i - j, j]
        return out

    @_njit(cache=True)
    def _nb_project(px0, py0, wxx, wxy, wyy, rest, tol, max_iter):  # pragma: no cover
        px = px0.copy()
        py = py0.copy()
        n = px.shape[0]
        gtx = np.zeros(n)
        gty = np.zeros(n)
        gx = np.empty(n)
        gy = np.empty(n)
        ns = n - 1
        ux = np.empty(ns)
        uy = np.empty(ns)
        c = np.empty(ns)
        ax = np.empty(ns)
        ay = np.empty(ns)
        diag = np.empty(ns)
        off = np.empty(max(ns - 1, 0))
        err = np.inf
        for _ in range(max_iter):
            err = 0.0
            for k in range(ns):
                dx = px[k + 1] - px[k]
                dy = py[k + 1] - py[k]
                dist = np.sqrt(dx * dx + dy * dy)
                c[k] = dist - rest
                err = max(err, abs(c[k]))
                ux[k] = dx / dist
                uy[k] = dy / dist
            if err < tol:
                break
            for k in range(ns):
                ax[k] = wxx[k] * ux[k] + wxy[k] * uy[k]
                ay[k] = wxy[k] * ux[k] + wyy[k] * uy[k]
                diag[k] = ux[k] * (ax[k] + wxx[k + 1] * ux[k] + wxy[k + 1] * uy[k]) + uy[k] * (
                    ay[k] + wxy[k + 1] * ux[k] + wyy[k + 1] * uy[k]
                )
            for k in range(ns - 1):
                off[k] = -(ux[k] * ax[k + 1] + uy[k] * ay[k + 1])
            lam, info = _nb_gtsv(off, diag, off, c)
            if info != 0:
                break
            gx[0] = 0.0
            gy[0] = 0.0
            for k in range(ns):
                gx[k + 1] = lam[k] * ux[k]
                gy[k + 1] = lam[k] * uy[k]
            for k in range(ns):
                gx[k] -= lam[k] * ux[k]
                gy[k] -= lam[k] * uy[k]
            for k in range(n):
                px[k] -= wxx[k] * gx[k] + wxy[k] * gy[k]
                py[k] -= wxy[k] * gx[k] + wyy[k] * gy[k]
                gtx[k] += gx[k]
                gty[k] += gy[k]
        return px, py, gtx, gty, err / rest

    @_njit(cache=True)
    def _nb_velocity_project(vx, vy, ux, uy, wxx, wxy, wyy):  # pragma: no cover - compiled
        n = vx.shape[0]
        ns = n - 1
        ax = np.empty(ns)
        ay = np.empty(ns)
        diag = np.empty(ns)
        rate = np.empty(ns)
        off = np.empty(max(ns - 1, 0))
        for k in range(ns):
            ax[k] = wxx[k] * ux[k] + wxy[k] * uy[k]
            ay[k] = wxy[k] * ux[k] + wyy[k] * uy[k]
            bx = wxx[k + 1] * ux[k] + wxy[k + 1] * uy[k]
            by = wxy[k + 1] * ux[k] + wyy[k + 1] * uy[k]
            diag[k] = ux[k] * (ax[k] + bx) + uy[k] * (ay[k] + by)
            rate[k] = ux[k] * (vx[k + 1] - vx[k]) + uy[k] * (vy[k + 1] - vy[k])
        for k in range(ns - 1):
            off[k] = -(ux[k] * ax[k + 1] + uy[k] * ay[k + 1])
        lam, info = _nb_gtsv(off, diag, off, rate)
        gx = np.zeros(n)
        gy = np.zeros(n)
        if info != 0:
            return vx.copy(), vy.copy(), gx, gy
        for k in range(ns):
            gx[k + 1] = lam[k] * ux[k]
            gy[k + 1] = lam[k] * uy[k]
        for k in range(ns):
            gx[k] -= lam[k] * ux[k]
            gy[k] -= lam[k] * uy[k]
        ox = np.empty(n)
        oy = np.empty(n)
        for k in range(n):
            ox[k] = vx[k] - (wxx[k] * gx[k] + wxy[k] * gy[k])
            oy[k] = vy[k] - (wxy[k] * gx[k] + wyy[k] * gy[k])
        return ox, oy, gx, gy

    @_njit(cache=True)
    def _nb_step(
        x, v, theta0, omega0, sat_f0, sat_l0, v_set, w_set, attach, masses, w_hose, on_floor,
        w_fixed, bend_factor, consts, flags,
    ):  # fmt: skip  # pragma: no cover - compiled
        """One step; returns (x_new, v_new, theta, omega, sat_f, sat_l, force)."""
        (dt, tau_servo, f_wheel, track, lat_fric, stick, mu_s, mu_k, gravity, inertia, m,
         kb, bend_scale, cap, rest, tol, hl, hw) = (
            consts[0], consts[1], consts[2], consts[3], consts[4], consts[5], consts[6],
            consts[7], consts[8], consts[9], consts[10], consts[11], consts[12], consts[13],
            consts[14], consts[15], consts[16], consts[17],
        )  # fmt: skip
        max_iter = flags[0]
        large_angle = flags[1] != 0
        contact = flags[2] != 0
        n = x.shape[0]
        alpha = min(1.0, dt / tau_servo)
        tau_lim = f_wheel * track
        theta = np.empty(3)
        omega = np.empty(3)
        tau = np.empty(3)
        f_lim = np.empty(3)
        c = np.empty(3)
        s = np.empty(3)
        vf_old = np.empty(3)
        vl_old = np.empty(3)
        vf_des = np.empty(3)
        for r in range(3):
            tq = inertia * alpha * (w_set[r] - omega0[r]) / dt
            tau[r] = min(max(tq, -tau_lim), tau_lim)
            omega[r] = omega0[r] + tau[r] * (dt / inertia)
            theta[r] = theta0[r] + omega[r] * dt
            f_lim[r] = 2.0 * f_wheel - abs(tau[r]) * (2.0 / track)
            c[r] = np.cos(theta[r])
            s[r] = np.sin(theta[r])
            vrx = v[attach[r], 0]
            vry = v[attach[r], 1]
            vf_old[r] = vrx * c[r] + vry * s[r]
            vl_old[r] = vry * c[r] - vrx * s[r]
            vf_des[r] = vf_old[r] + alpha * (v_set[r] - vf_old[r])
        lat_lim = lat_fric * m * gravity

        # implicit bending
        d2 = np.empty((n - 2, 2))
        for k in range(n - 2):
            for q in range(2):
                d2[k, q] = x[k, q] - 2.0 * x[k + 1, q] + x[k + 2, q]
        if large_angle:
            xm = np.empty((n, 2))
            for k in range(n):
                for q in range(2):
                    xm[k, q] = x[k, q] + (0.5 * dt) * v[k, q]
            t = np.empty((n - 1, 2))
            for k in range(n - 1):
                t0 = xm[k + 1, 0] - xm[k, 0]
                t1 = xm[k + 1, 1] - xm[k, 1]
                norm = np.sqrt(t0 * t0 + t1 * t1)
                t[k, 0] = t0 / norm
                t[k, 1] = t1 / norm
            factor = np.zeros((3, n))
            for k in range(n):
                factor[2, k] = masses[k]
            sw = np.empty(n - 2)
            for k in range(n - 2):
                cos_phi = t[k, 0] * t[k + 1, 0] + t[k, 1] * t[k + 1, 1]
                wgt = min(2.0 / max(1.0 + cos_phi, 2.0 / cap), cap)
                d2[k, 0] *= wgt
                d2[k, 1] *= wgt
                sw[k] = bend_scale * wgt
            for k in range(n - 2):
                factor[2, k] += sw[k]
            for k in range(n - 2):
                factor[2, k + 1] += 4.0 * sw[k]
            for k in range(n - 2):
                factor[2, k + 2] += sw[k]
            for k in range(n - 2):
                factor[1, k + 1] -= 2.0 * sw[k]
            for k in range(n - 2):
                factor[1, k + 2] -= 2.0 * sw[k]
            for k in range(n - 2):
                factor[0, k + 2] += sw[k]
            _nb_pbtrf(factor)
        else:
            factor = bend_factor
        kx = np.zeros((n, 2))
        for k in range(n - 2):
            for q in range(2):
                kx[k, q] += d2[k, q]
        for k in range(n - 2):
            for q in range(2):
                kx[k + 1, q] -= 2.0 * d2[k, q]
        for k in range(n - 2):
            for q in range(2):
                kx[k + 2, q] += d2[k, q]
        rhs = np.empty((n, 2))
        for k in range(n):
            for q in range(2):
                rhs[k, q] = masses[k] * v[k, q] - (dt * kb) * kx[k, q]
        v1 = _nb_pbtrs(factor, rhs)

        dv = np.empty(n)
        for k in range(n):
            resting = v[k, 0] * v[k, 0] + v[k, 1] * v[k, 1] < stick * stick
            dv[k] = (mu_s if resting else mu_k) * (gravity * dt)
        for r in range(3):
            dv[attach[r]] = 0.0
        px = x[:, 0].copy()
        py = x[:, 1].copy()
        ux = np.empty(n - 1)
        uy = np.empty(n - 1)
        for k in range(n - 1):
            dx = px[k + 1] - px[k]
            dy = py[k + 1] - py[k]
            dist = np.sqrt(dx * dx + dy * dy)
            ux[k] = dx / dist
            uy[k] = dy / dist
        wxx = w_hose.copy()
        wxy = np.zeros(n)
        wyy = w_hose.copy()

        sat_f = sat_f0.copy()
        sat_l = sat_l0.copy()
        inv_dt2 = 1.0 / (dt * dt)
        qx = px
        qy = py
        fx = np.zeros(3)
        fy = np.zeros(3)
        vf = np.empty(3)
        vl = np.empty(3)
        over_f = np.empty(3)
        over_l = np.empty(3)
        req_f = np.empty(3)
        req_l = np.empty(3)
        tx = np.empty(n)
        ty = np.empty(n)
        for _ in range(8):
            vpx = v1[:, 0].copy()
            vpy = v1[:, 1].copy()
            for r in range(3):
                free_f = sat_f[r] != 0
                free_l = sat_l[r] != 0
                vf[r] = vf_old[r] + (dt / m) * f_lim[r] * sat_f[r] if free_f else vf_des[r]
                vl[r] = vl_old[r] + (dt / m) * lat_lim * sat_l[r] if free_l else 0.0
                a = attach[r]
                vpx[a] = vf[r] * c[r] - vl[r] * s[r]
                vpy[a] = vf[r] * s[r] + vl[r] * c[r]
                wf = (1.0 if free_f else 0.0) / m
                wl = (1.0 if free_l else 0.0) / m
                cc = c[r] * c[r]
                cs = c[r] * s[r]
                ss = s[r] * s[r]
                wxx[a] = wf * cc + wl * ss
                wxy[a] = (wf - wl) * cs
                wyy[a] = wf * ss + wl * cc
            vpx, vpy, gvx, gvy = _nb_velocity_project(vpx, vpy, ux, uy, wxx, wxy, wyy)
            for k in range(n):
                speed = np.sqrt(vpx[k] * vpx[k] + vpy[k] * vpy[k])
                keep = max(0.0, 1.0 - dv[k] / max(speed, 1e-300))
                tx[k] = px[k] + dt * (vpx[k] * keep)
                ty[k] = py[k] + dt * (vpy[k] * keep)
            qx, qy, gx, gy, _err = _nb_project(tx, ty, wxx, wxy, wyy, rest, tol, max_iter)
            best_f = -np.inf
            best_l = -np.inf
            wf_i = 0
            wl_i = 0
            for r in range(3):
                a = attach[r]
                fx[r] = -(gvx[a] / dt + gx[a] * inv_dt2)
                fy[r] = -(gvy[a] / dt + gy[a] * inv_dt2)
                req_f[r] = m * (vf_des[r] - vf_old[r]) / dt - (fx[r] * c[r] + fy[r] * s[r])
                req_l[r] = -m * vl_old[r] / dt - (fy[r] * c[r] - fx[r] * s[r])
                over_f[r] = 0.0 if sat_f[r] != 0 else abs(req_f[r]) / f_lim[r] - 1.0
                over_l[r] = 0.0 if sat_l[r] != 0 else abs(req_l[r]) / lat_lim - 1.0
                if over_f[r] > best_f:
                    best_f = over_f[r]
                    wf_i = r
                if over_l[r] > best_l:
                    best_l = over_l[r]
                    wl_i = r
            if max(over_f[wf_i], over_l[wl_i]) > 0.0:
                if over_f[wf_i] >= over_l[wl_i]:
                    sat_f[wf_i] = np.sign(req_f[wf_i])
                else:
                    sat_l[wl_i] = np.sign(req_l[wl_i])
                continue
            best_f = -np.inf
            best_l = -np.inf
            bf_i = 0
            bl_i = 0
            for r in range(3):
                a = attach[r]
                nvx = (qx[a] - px[a]) / dt
                nvy = (qy[a] - py[a]) / dt
                bfr = -sat_f[r] * (vf_des[r] - (nvx * c[r] + nvy * s[r])) if sat_f[r] != 0 else 0.0
                blr = sat_l[r] * (nvy * c[r] - nvx * s[r]) if sat_l[r] != 0 else 0.0
                over_f[r] = bfr
                over_l[r] = blr
                if bfr > best_f:
                    best_f = bfr
                    bf_i = r
                if blr > best_l:
                    best_l = blr
                    bl_i = r
            if max(over_f[bf_i], over_l[bl_i]) <= 1e-9:
                break
            if over_f[bf_i] >= over_l[bl_i]:
                sat_f[bf_i] = 0.0
            else:
                sat_l[bl_i] = 0.0

        if contact:
            qx, qy = _nb_contact(qx, qy, theta, attach, on_floor, w_fixed, hl, hw, rest, tol,
                                 max_iter)  # fmt: skip
        x_new = np.empty((n, 2))
        v_new = np.empty((n, 2))
        for k in range(n):
            x_new[k, 0] = qx[k]
            x_new[k, 1] = qy[k]
            v_new[k, 0] = (qx[k] - x[k, 0]) / dt
            v_new[k, 1] = (qy[k] - x[k, 1]) / dt
        force = np.empty(3)
        for r in range(3):
            force[r] = np.sqrt(fx[r] * fx[r] + fy[r] * fy[r])
        return x_new, v_new, theta, omega, sat_f, sat_l, force

    @_njit(cache=True)
    def _nb_contact(qx, qy, theta, attach, on_floor, w_fixed, hl, hw, rest, tol, max_iter):
        # pragma: no cover - compiled
        n = qx.shape[0]
        c = np.cos(theta)
        s = np.sin(theta)
        for _ in range(2):
            dx = np.zeros(n)
            dy = np.zeros(n)
            any_inside = False
            for k in range(n):
                if not on_floor[k]:
                    continue
                sx = 0.0
                sy = 0.0
                for r in range(3):
                    a = attach[r]
                    rx = qx[k] - qx[a]
                    ry = qy[k] - qy[a]
                    fwd = rx * c[r] + ry * s[r]
                    lat = ry * c[r] - rx * s[r]
                    pen_f = hl - abs(fwd)
                    pen_l = hw - abs(lat)
                    inside = pen_f > 0 and pen_l > 0
                    along = pen_f <= pen_l
                    df = np.sign(fwd) * pen_f if inside and along else 0.0
                    dl = np.sign(lat) * pen_l if inside and not along else 0.0
                    if inside:
                        any_inside = True
                    if r == 0:
                        sx = df * c[r] - dl * s[r]
                        sy = df * s[r] + dl * c[r]
                    else:
                        sx = sx + (df * c[r] - dl * s[r])
                        sy = sy + (df * s[r] + dl * c[r])
                dx[k] = sx
                dy[k] = sy
            if not any_inside:
                break
            qx = qx.copy()
            qy = qy.copy()
            for k in range(n):
                if on_floor[k]:
                    qx[k] += dx[k]
                    qy[k] += dy[k]
            qx, qy, _gx, _gy, _e = _nb_project(qx, qy, w_fixed[0], w_fixed[1], w_fixed[2],
                                               rest, tol, max_iter)  # fmt: skip
        return qx, qy
