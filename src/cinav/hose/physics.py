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
    ) -> None:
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
        for _ in range(int(n_steps)):
            self._step_once(v_set, w_set)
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
