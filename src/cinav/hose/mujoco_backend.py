"""MuJoCo (>= 4.0) as a second physics and a second renderer of the hose-transport rig (chapter 4).

The thesis's rig was real (4.2.1, 4.3.1); :mod:`cinav.hose.physics` and :mod:`cinav.hose.camera`
replace it with our own models. This module gives an independent pair, so that neither the
controller's results nor the perception's accuracy rest on one model alone:

* :class:`MujocoHoseSimulator`: the 2 m hose as MuJoCo 4's 1-D ``flexcomp`` discrete elastic rod
  (bending ``EI`` from :class:`~cinav.hose.physics.PhysicsParams`, inextensible edges by edge
  equality constraints, frictional contact with a floor plane, gravity), three differential-drive
  robot boxes on planar joints driven by force-limited velocity servos, each holding its hose node
  through a ``connect`` equality (a ball bearing: it passes force, no torque). Same API as
  :class:`~cinav.hose.physics.HoseSimulator`.
* :func:`render_mujoco`: the overhead camera's view through MuJoCo's OpenGL renderer (offscreen,
  EGL or OSMesa), with the camera pose and intrinsics of :class:`~cinav.hose.camera.OverheadCamera`.
* :func:`compare_physics`: the two physics from the same start under the same setpoints.

MuJoCo is an optional extra (``pip install "cinav[mujoco]"``); the offscreen renderer needs
Debian's ``libegl1`` (or ``libosmesa6``). ``MUJOCO_GL`` is set to ``egl`` when not set already;
it must be set before :mod:`mujoco` is first imported.
"""

from __future__ import annotations

import functools
import itertools
import numbers
import os
from dataclasses import dataclass
from typing import cast

import numpy as np

from cinav._checks import check_random_state
from cinav.config import Config
from cinav.errors import ConfigError, InputError
from cinav.hose.camera import OverheadCamera, drawable_state, hose_heights
from cinav.hose.physics import HoseSimulator, PhysicsParams, wheel_limited_setpoints
from cinav.hose.state import HoseGeometry, HoseState

__all__ = [
    "MujocoHoseSimulator",
    "MujocoLighting",
    "compare_physics",
    "mujoco_available",
    "render_mujoco",
]

_GRAVITY = 9.81
#: MuJoCo's own integration step (s): ``params.dt`` is split into steps of at most this.
MUJOCO_DT = 0.0025
#: Gain (N per m/s) of the velocity servos: a 1 N load costs 1/200 m/s of speed error.
_SERVO_GAIN = 200.0


def _import_mujoco():
    """Import mujoco, choosing a headless OpenGL backend first (EGL) unless one is set."""
    os.environ.setdefault("MUJOCO_GL", "egl")
    try:
        import mujoco
    except ImportError as exc:  # pragma: no cover - depends on the installation
        raise ConfigError("MuJoCo >= 4.0 is needed here: pip install 'cinav[mujoco]'") from exc
    major = int(str(mujoco.__version__).split(".")[0])
    if major < 4:  # pragma: no cover - depends on the installation
        raise ConfigError(f"MuJoCo >= 4.0 needed (1-D flexcomp rods), found {mujoco.__version__}")
    return mujoco


def mujoco_available(rendering: bool = False) -> tuple[bool, str]:
    """Whether MuJoCo >= 4.0 (and, with ``rendering``, an offscreen OpenGL context) works here.

    Returns ``(ok, reason)``; ``reason`` says what is missing.
    """
    try:
        mujoco = _import_mujoco()
    except ConfigError as exc:
        return False, str(exc)
    if not rendering:
        return True, ""
    try:
        m = mujoco.MjModel.from_xml_string("<mujoco><worldbody/></mujoco>")
        with mujoco.Renderer(m, 8, 8) as r:
            r.render()
    except Exception as exc:
        return False, (
            f"no offscreen OpenGL for MuJoCo (MUJOCO_GL={os.environ.get('MUJOCO_GL')}): {exc}; "
            "install Debian's libegl1 or libosmesa6 (MUJOCO_GL=osmesa); MUJOCO_GL must be set "
            "before mujoco is first imported"
        )
    return True, ""


# -- physics -----------------------------------------------------------------------------------
def _fmt(values) -> str:
    return " ".join(f"{float(v):.9g}" for v in np.ravel(values))


def _physics_xml(geom: HoseGeometry, params: PhysicsParams, dt: float) -> str:
    """The MJCF of the rig: floor, straight rest hose along x, robots on their grid nodes.

    The hose is built straight (its rest shape: a zero reference curvature) and the robots'
    bodies sit on their nodes in ``qpos0``, so that the bearings' anchors coincide there; the
    actual start is set through ``qpos``.
    """
    n = geom.n_nodes
    seg = geom.segment_length_m
    r = geom.hose_diameter_m / 2.0
    # EI = E * pi r^4 / 4 for the flex's circular section
    young = params.hose_bending_stiffness / (np.pi * r**4 / 4.0)
    mass = params.hose_mass_per_m * geom.hose_length_m
    x0 = -0.5 * geom.hose_length_m
    hx, hy, hz = geom.robot_length_m / 2, geom.robot_width_m / 2, geom.robot_height_m / 2
    f_fwd = 2.0 * params.wheel_force_max_n
    tau = params.wheel_force_max_n * params.wheel_track_m
    f_lat = params.lateral_friction * (params.robot_mass_kg + mass / n) * _GRAVITY
    tc = params.servo_time_constant_s
    k = _SERVO_GAIN
    inertia_z = params.robot_mass_kg * (geom.robot_length_m**2 + geom.robot_width_m**2) / 12.0
    k_yaw = _SERVO_GAIN * inertia_z / params.robot_mass_kg
    bodies, acts, eqs = [], [], []
    for i, node in enumerate(geom.attach_nodes):
        bodies.append(
            f'<body name="robot{i}" pos="{_fmt([x0 + node * seg, 0.0, hz])}">'
            f'<joint name="robot{i}_x" type="slide" axis="1 0 0"/>'
            f'<joint name="robot{i}_y" type="slide" axis="0 1 0"/>'
            f'<joint name="robot{i}_yaw" type="hinge" axis="0 0 1"/>'
            f'<geom type="box" size="{_fmt([hx, hy, hz])}" mass="{params.robot_mass_kg}" '
            'contype="0" conaffinity="0"/>'
            f'<site name="robot{i}_site"/></body>'
        )
        servo = f'dyntype="filterexact" dynprm="{tc}" gaintype="fixed" biastype="affine"'
        acts.append(
            f'<general name="robot{i}_forward" site="robot{i}_site" gear="1 0 0 0 0 0" {servo} '
            f'gainprm="{k}" biasprm="0 0 {-k}" forcelimited="true" forcerange="{-f_fwd} {f_fwd}"/>'
            f'<general name="robot{i}_turn" joint="robot{i}_yaw" {servo} gainprm="{k_yaw}" '
            f'biasprm="0 0 {-k_yaw}" forcelimited="true" forcerange="{-tau} {tau}"/>'
            # the wheels' sideways grip: a stiff damper towards zero lateral speed, capped at
            # mu m g (Coulomb friction, regularised)
            f'<general name="robot{i}_grip" site="robot{i}_site" gear="0 1 0 0 0 0" '
            f'gainprm="0" biastype="affine" biasprm="0 0 {-k}" forcelimited="true" '
            f'forcerange="{-f_lat} {f_lat}"/>'
        )
        eqs.append(
            f'<connect name="bearing{i}" body1="robot{i}" body2="hose_{node}" '
            f'anchor="0 0 {-(hz - r):.9g}" solref="0.005 1"/>'
        )
    return f"""<mujoco model="hose_rig">
  <option timestep="{dt:.9g}" integrator="discrete" solver="Newton" gravity="0 0 {-_GRAVITY}"/>
  <worldbody>
    <geom name="floor" type="plane" size="10 10 0.1"
          friction="{params.hose_friction} 0.005 0.0001"/>
    {"".join(bodies)}
    <flexcomp name="hose" type="grid" dim="1" count="{n} 1 1" spacing="{_fmt([seg] * 3)}"
              radius="{r:.9g}" mass="{mass:.9g}" pos="0 0 {r:.9g}">
      <edge equality="true" solref="0.005 1"/>
      <elasticity young="{young:.9g}" damping="{params.hose_damping_s}"/>
      <contact friction="{params.hose_friction}" condim="3" selfcollide="none"/>
    </flexcomp>
  </worldbody>
  <equality>{"".join(eqs)}</equality>
  <actuator>{"".join(acts)}</actuator>
</mujoco>"""


class MujocoHoseSimulator:
    """The robots-and-hose physics in MuJoCo >= 4.0, with the API of :class:`HoseSimulator`.

    Parameters
    ----------
    state : HoseState
        Starting state; checked and projected onto exact segment lengths exactly as by
        :class:`HoseSimulator` (which this class uses for that and for the compasses' field).
    params : PhysicsParams, optional
        The same constants as the default physics: hose mass, ``EI``, friction, damping; robot
        mass, wheel forces and speeds, lateral grip, servo time constant; compasses. ``dt`` is
        the step of :meth:`step`, split into MuJoCo steps of at most ``MUJOCO_DT``.
    random_state : None, int or numpy.random.Generator
        Seeds the compass disturbance field (the same field as ``HoseSimulator`` with the same
        seed) and the compass noise.

    Notes
    -----
    The thesis gives no model of the rig (4.2.1); this is the second of ours (decisions):

    * Hose: a 1-D ``flexcomp`` discrete elastic rod (bending and torsion, circular 1 cm section,
      ``young = EI / (pi r^4 / 4)``, Rayleigh damping ``hose_damping_s``), its straight shape at
      rest; edge equality constraints keep the segment lengths (softly, as every MuJoCo
      constraint: within 0.3 % on a slack hose, 1.5-2 % at the robots' full pull of 4-5 N,
      with ``solref`` 5 ms, twice ``MUJOCO_DT``, the stiffest MuJoCo allows); contact with
      the floor plane with Coulomb friction ``hose_friction`` (MuJoCo has one friction
      coefficient: no static one).
    * Robots: boxes on two horizontal slides and a yaw hinge (the floor carries their weight;
      they do not tip). Forward speed and yaw rate follow the setpoint through a first-order
      filter (``servo_time_constant_s``) and a stiff velocity servo limited to the two wheels'
      force (``2 wheel_force_max_n``) and torque (``wheel_force_max_n * wheel_track_m``);
      unlike the default model, turning does not use up forward force. Sideways the wheels
      grip through a damper towards zero lateral speed limited to ``lateral_friction * m g``.
    * Bearings: a ``connect`` equality between the robot's body (at the hose's height under
      its centre) and its hose node: a ball joint, so the hose never turns a robot. The
      attachment force is that equality's horizontal constraint force.
    """

    def __init__(
        self,
        state: HoseState,
        params: PhysicsParams | None = None,
        *,
        random_state=None,
    ) -> None:
        mujoco = _import_mujoco()
        if params is None:
            params = PhysicsParams()
        self._rng = check_random_state(random_state)
        # validation, exact segment lengths and the compass field, as in the default physics
        self._reference = HoseSimulator(state, params, random_state=self._rng)
        start = self._reference.state
        self.params = params
        self.geometry = start.geometry
        geom = self.geometry
        n_sub = int(np.ceil(params.dt / MUJOCO_DT - 1e-9))
        self._n_sub = n_sub
        self._mj = mujoco
        self.model = mujoco.MjModel.from_xml_string(_physics_xml(geom, params, params.dt / n_sub))
        self.data = mujoco.MjData(self.model)
        m, d = self.model, self.data
        name = functools.partial(mujoco.mj_name2id, m)
        obj = mujoco.mjtObj
        self._robot_body = np.array([name(obj.mjOBJ_BODY, f"robot{i}") for i in range(3)])
        jnt = [
            [name(obj.mjOBJ_JOINT, f"robot{i}_{a}") for a in ("x", "y", "yaw")] for i in range(3)
        ]
        self._robot_qpos = m.jnt_qposadr[np.array(jnt)]
        self._robot_dof = m.jnt_dofadr[np.array(jnt)]
        self._act_fwd = np.array([name(obj.mjOBJ_ACTUATOR, f"robot{i}_forward") for i in range(3)])
        self._act_turn = np.array([name(obj.mjOBJ_ACTUATOR, f"robot{i}_turn") for i in range(3)])
        self._eq = np.array([name(obj.mjOBJ_EQUALITY, f"bearing{i}") for i in range(3)])
        # hose vertex bodies hose_0 .. hose_{n-1}, each with slides along x, y, z
        vb = np.array([name(obj.mjOBJ_BODY, f"hose_{k}") for k in range(geom.n_nodes)])
        if np.any(vb < 0):  # pragma: no cover - the flexcomp's naming is MuJoCo 4's
            raise ConfigError("MuJoCo: the flexcomp did not create the bodies hose_0 .. hose_N")
        self._vertex_qpos = np.stack([m.jnt_qposadr[m.body_jntadr[vb] + a] for a in range(3)], 1)
        self._vertex_body_pos = m.body_pos[vb].copy()
        # the start: qpos0 holds the straight rod and the robots on its grid nodes
        att = np.array(geom.attach_nodes)
        d.qpos[self._vertex_qpos[:, 0]] = start.hose[:, 0] - self._vertex_body_pos[:, 0]
        d.qpos[self._vertex_qpos[:, 1]] = start.hose[:, 1] - self._vertex_body_pos[:, 1]
        d.qpos[self._robot_qpos[:, 0]] = start.robots[:, 0] - self._vertex_body_pos[att, 0]
        d.qpos[self._robot_qpos[:, 1]] = start.robots[:, 1] - self._vertex_body_pos[att, 1]
        d.qpos[self._robot_qpos[:, 2]] = start.robots[:, 2]
        v0 = start.robot_velocity
        th = start.robots[:, 2]
        d.qvel[self._robot_dof[:, 0]] = v0[:, 0] * np.cos(th)
        d.qvel[self._robot_dof[:, 1]] = v0[:, 0] * np.sin(th)
        d.qvel[self._robot_dof[:, 2]] = v0[:, 1]
        d.qvel[m.jnt_dofadr[m.body_jntadr[vb[att]]]] = v0[:, 0] * np.cos(th)
        d.qvel[m.jnt_dofadr[m.body_jntadr[vb[att]]] + 1] = v0[:, 0] * np.sin(th)
        # the servos' filter states start at the robots' own speeds
        d.act[m.actuator_actadr[self._act_fwd]] = v0[:, 0]
        d.act[m.actuator_actadr[self._act_turn]] = v0[:, 1]
        d.ctrl[self._act_fwd] = v0[:, 0]
        d.ctrl[self._act_turn] = v0[:, 1]
        self._t0 = float(start.t)
        mujoco.mj_forward(m, d)
        self._force = np.zeros(3)

    # ------------------------------------------------------------------ public
    @property
    def state(self) -> HoseState:
        """A copy of the current state (the hose's vertices projected on the floor)."""
        d = self.data
        theta = d.qpos[self._robot_qpos[:, 2]]
        xy = d.xpos[self._robot_body, :2]
        vx = d.qvel[self._robot_dof[:, 0]]
        vy = d.qvel[self._robot_dof[:, 1]]
        vf = vx * np.cos(theta) + vy * np.sin(theta)
        return HoseState(
            t=self._t0 + float(d.time),
            robots=np.column_stack([xy, _wrap(theta)]),
            hose=d.flexvert_xpos[:, :2].copy(),
            robot_velocity=np.column_stack([vf, d.qvel[self._robot_dof[:, 2]]]),
            attachment_force=self._force.copy(),
            geometry=self.geometry,
        )

    @property
    def node_heights(self) -> np.ndarray:
        """Heights (m) of the hose vertices' centres (the physics is not planar here)."""
        return self.data.flexvert_xpos[:, 2].copy()

    def step(self, setpoints: np.ndarray, n_steps: int = 1) -> HoseState:
        """Advance ``n_steps * params.dt`` seconds; see :meth:`HoseSimulator.step`."""
        forward, yaw = wheel_limited_setpoints(setpoints, n_steps, self.params)
        m, d = self.model, self.data
        d.ctrl[self._act_fwd] = forward
        d.ctrl[self._act_turn] = yaw
        for _ in range(int(n_steps) * self._n_sub):
            self._mj.mj_step(m, d)
        if n_steps:
            self._force = self._bearing_forces()
        return self.state

    def compass(self, i: int) -> float:
        """Robot ``i``'s compass reading (rad): heading + the default physics' field + noise."""
        if isinstance(i, bool) or not isinstance(i, numbers.Integral) or not 0 <= i < 3:
            raise InputError(f"i: expected a robot index 0, 1 or 2, got {i!r}")
        noise = self._rng.normal(0.0, np.deg2rad(self.params.compass_noise_deg))
        theta = self.data.qpos[self._robot_qpos[i, 2]]
        bias = self._reference.compass_bias(self.data.xpos[self._robot_body[i], :2])
        return float(_wrap(theta + bias + noise))

    # ----------------------------------------------------------------- private
    def _bearing_forces(self) -> np.ndarray:
        d = self.data
        eq_rows = np.flatnonzero(d.efc_type == self._mj.mjtConstraint.mjCNSTR_EQUALITY)
        out = np.zeros(3)
        for i, eq in enumerate(self._eq):
            rows = eq_rows[d.efc_id[eq_rows] == eq]
            if len(rows) == 3:  # a connect's rows: x, y, z of the anchor gap (world frame)
                out[i] = float(np.hypot(d.efc_force[rows[0]], d.efc_force[rows[1]]))
        return out


def _wrap(angle):
    return (np.asarray(angle) + np.pi) % (2.0 * np.pi) - np.pi


def _scripted_setpoints(t: float) -> np.ndarray:
    """The comparison's script: all three advance; the leader turns a little, then back."""
    sp = np.zeros((3, 2))
    sp[:, 0] = [0.10, 0.06, 0.03]
    sp[0, 1] = 0.15 * np.sin(2.0 * np.pi * t / 8.0)
    return sp


def compare_physics(seed: int = 0, seconds: float = 10.0) -> dict:
    """Run both physics from the same random start under the same scripted setpoints.

    Parameters
    ----------
    seed : int
        Seeds :func:`cinav.hose.task.random_start` and both simulators.
    seconds : float
        Simulated time (s), sampled every 0.1 s.

    Returns
    -------
    dict
        ``robot_distance_mean`` / ``_max`` (m): distance between the two physics' robot
        positions over the samples (all robots); ``hose_distance_mean`` / ``_max`` (m): mean
        distance between corresponding hose nodes; ``force_default`` and ``force_mujoco``:
        per robot mean and peak attachment force (N); ``strain_mujoco_max``: the largest
        relative segment length error of MuJoCo's hose; ``ms_per_step`` for both.

    Notes
    -----
    The script (robot 0 at 0.10 m/s with a slow ±0.15 rad/s weave, robots 1 and 2 at 0.06
    and 0.03 m/s) stretches the hose taut within a few seconds, so both the free and the
    dragging regimes are compared.
    """
    import time

    from cinav.hose.task import random_start

    if isinstance(seed, bool) or not isinstance(seed, numbers.Integral):
        raise InputError(f"seed: expected an int, got {seed!r}")
    if not (isinstance(seconds, numbers.Real) and 0 < seconds <= 600):
        raise InputError(f"seconds: expected a number in (0, 600], got {seconds!r}")
    start = random_start(int(seed))
    params = PhysicsParams()
    sims = {
        "default": HoseSimulator(start, params, random_state=int(seed)),
        "mujoco": MujocoHoseSimulator(start, params, random_state=int(seed)),
    }
    per_sample = max(1, round(0.1 / params.dt))
    n_samples = max(1, round(seconds / (per_sample * params.dt)))
    rec = {k: {"robots": [], "hose": [], "force": []} for k in sims}
    timing = dict.fromkeys(sims, 0.0)
    for s in range(n_samples):
        sp = _scripted_setpoints(s * per_sample * params.dt)
        for key, sim in sims.items():
            t0 = time.perf_counter()
            st = sim.step(sp, per_sample)
            timing[key] += time.perf_counter() - t0
            rec[key]["robots"].append(st.robots[:, :2])
            rec[key]["hose"].append(st.hose)
            rec[key]["force"].append(st.attachment_force)
    arr = {k: {f: np.array(v) for f, v in r.items()} for k, r in rec.items()}
    dr = np.linalg.norm(arr["default"]["robots"] - arr["mujoco"]["robots"], axis=2)
    dh = np.linalg.norm(arr["default"]["hose"] - arr["mujoco"]["hose"], axis=2).mean(axis=1)
    hose_mj = arr["mujoco"]["hose"]
    seg = np.linalg.norm(np.diff(hose_mj, axis=1), axis=2)
    n_steps = n_samples * per_sample
    return {
        "seed": int(seed),
        "seconds": n_samples * per_sample * params.dt,
        "robot_distance_mean": float(dr.mean()),
        "robot_distance_max": float(dr.max()),
        "robot_distance_final": dr[-1].tolist(),
        "hose_distance_mean": float(dh.mean()),
        "hose_distance_max": float(dh.max()),
        "force_default": {
            "mean": arr["default"]["force"].mean(axis=0).tolist(),
            "peak": arr["default"]["force"].max(axis=0).tolist(),
        },
        "force_mujoco": {
            "mean": arr["mujoco"]["force"].mean(axis=0).tolist(),
            "peak": arr["mujoco"]["force"].max(axis=0).tolist(),
        },
        "strain_mujoco_max": float(np.abs(seg / start.geometry.segment_length_m - 1.0).max()),
        "ms_per_step": {k: 1e3 * v / n_steps for k, v in timing.items()},
    }


# -- rendering ---------------------------------------------------------------------------------
_FLOOR_RGB = (232, 222, 186)
_ROBOT_RGB = (38, 72, 190)
_HOSE_RGB = (32, 32, 36)
_CASTER_RGB = (150, 150, 150)
_LAMP_XYZ = (0.6, 1.8, 3.2)
_NOISE_SIGMA = 2.5


@dataclass(frozen=True)
class MujocoLighting(Config):
    """Light levels of :func:`render_mujoco`'s scene (fractions of full white).

    Attributes
    ----------
    ambient : float
        Light from everywhere (the room's other lamps and walls): it lights shadows too.
    fill : float
        A dim fill light from the camera (MuJoCo's headlight).
    lamp : float
        The ceiling lamp above the far side of the task area: the light that casts the shadows
        and the floor's specular highlight.
    """

    ambient: float = 0.25
    fill: float = 0.15
    lamp: float = 0.75

    def __post_init__(self) -> None:
        for name in ("ambient", "fill", "lamp"):
            value = getattr(self, name)
            # cast: typeshed's numbers.Real has no float operations (a no-op at run time)
            if not (isinstance(value, numbers.Real) and 0.0 <= cast(float, value) <= 1.0):
                raise ConfigError(f"{name}: expected a light level in [0, 1], got {value!r}")


def _render_xml(camera: OverheadCamera, lighting: MujocoLighting) -> str:
    """The static scene (tiled floor, lamp, camera); robots and hose are added per frame."""
    rot = camera.rotation
    right, up = rot[0], -rot[1]
    fovy = np.degrees(2.0 * np.arctan((camera.height / 2.0) / camera.focal_px))
    floor = _fmt(np.array(_FLOOR_RGB) / 255.0)
    grout = _fmt(np.array(_FLOOR_RGB) / 255.0 * 0.92)
    return f"""<mujoco model="hose_camera">
  <visual>
    <global offwidth="{camera.width}" offheight="{camera.height}"/>
    <quality shadowsize="4096"/>
    <headlight ambient="{_fmt([lighting.ambient] * 3)}" diffuse="{_fmt([lighting.fill] * 3)}"
               specular="0 0 0"/>
    <map znear="0.05" zfar="20"/>
  </visual>
  <asset>
    <texture name="tiles" type="2d" builtin="flat" width="512" height="512" mark="edge"
             rgb1="{floor}" rgb2="{grout}" markrgb="{grout}"/>
    <material name="floor" texture="tiles" texrepeat="{1 / 0.30:.6g} {1 / 0.30:.6g}"
              texuniform="true" specular="0.6" shininess="0.6" reflectance="0"/>
  </asset>
  <worldbody>
    <light name="lamp" pos="{_fmt(_LAMP_XYZ)}" dir="0 0 -1" directional="false" castshadow="true"
           cutoff="80" exponent="1" diffuse="{_fmt([lighting.lamp] * 3)}" specular="0.6 0.6 0.6"
           attenuation="1 0 0"/>
    <geom type="plane" size="6 6 0.1" material="floor"/>
    <camera name="overhead" pos="{_fmt(camera.centre)}" xyaxes="{_fmt([*right, *up])}"
            fovy="{fovy:.9g}"/>
  </worldbody>
</mujoco>"""


@functools.lru_cache(maxsize=4)
def _scene(camera: OverheadCamera, lighting: MujocoLighting):
    """Model, data and offscreen renderer of one camera (cached: GL contexts are costly)."""
    mujoco = _import_mujoco()
    model = mujoco.MjModel.from_xml_string(_render_xml(camera, lighting))
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    renderer = mujoco.Renderer(model, camera.height, camera.width, max_geom=2000)
    renderer.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = True
    return mujoco, model, data, renderer


def _add_geom(mujoco, scene, kind, size, pos, mat, rgba, specular=0.3, shininess=0.3) -> None:
    if scene.ngeom >= scene.maxgeom:  # pragma: no cover - 2000 geoms hold any rig
        raise ConfigError("render_mujoco: the scene's geom buffer is full")
    g = scene.geoms[scene.ngeom]
    mujoco.mjv_initGeom(
        g,
        kind,
        np.asarray(size, float),
        np.asarray(pos, float),
        np.asarray(mat, float).ravel(),
        np.asarray(rgba, np.float32),
    )
    g.specular = specular
    g.shininess = shininess
    scene.ngeom += 1


def render_mujoco(
    state: HoseState,
    camera: OverheadCamera | None = None,
    *,
    rng=None,
    lighting: MujocoLighting | None = None,
) -> np.ndarray:
    """Render the overhead camera's view of a hose state with MuJoCo's OpenGL renderer.

    An independent second renderer for :mod:`cinav.hose.perception` (thesis 4.3.1-4.3.2: a
    bright floor "close to the white color" with yellowish tiles, "white, uniform illumination,
    which may produce strong reflections", blue SR1 boxes, a dark 1 cm hose). The scene: a
    tiled floor of a slightly specular material, one ceiling lamp (a spot light with shadows)
    and a dim headlight; the robots as blue boxes (15 × 14 × 10 cm, table C.4) with a grey
    caster disc on the roof; the hose as dark capsules along its nodes, at the heights of
    :func:`cinav.hose.camera.hose_heights` (on the floor, climbing onto the casters); then
    Gaussian sensor noise of 2.5 grey levels.

    Parameters
    ----------
    state : HoseState
    camera : OverheadCamera, optional
        Pose and intrinsics: MuJoCo's camera gets the same centre, axes and vertical field of
        view ``2 atan(h / 2f)`` (square pixels, principal point at the centre, as here).
    rng : None, int or numpy.random.Generator
        Draws the sensor noise; same seed, same image.
    lighting : MujocoLighting, optional
        Light levels; see :class:`MujocoLighting`.

    Returns
    -------
    ndarray, shape (height, width, 3), uint8
        RGB image.
    """
    cam = camera or OverheadCamera()
    if not isinstance(cam, OverheadCamera):
        raise InputError(f"camera: expected an OverheadCamera, got {type(cam).__name__}")
    if not isinstance(state, HoseState):
        raise InputError(f"state: expected a HoseState, got {type(state).__name__}")
    robots, hose = drawable_state(state)
    gen = check_random_state(rng)
    light = MujocoLighting() if lighting is None else lighting
    if not isinstance(light, MujocoLighting):
        raise InputError(f"lighting: expected a MujocoLighting, got {type(light).__name__}")
    mujoco, _model, data, renderer = _scene(cam, light)
    g = state.geometry
    renderer.update_scene(data, camera="overhead")
    scene = renderer.scene
    gt = mujoco.mjtGeom
    blue = np.array([*_ROBOT_RGB, 255]) / 255.0
    grey = np.array([*_CASTER_RGB, 255]) / 255.0
    dark = np.array([*_HOSE_RGB, 255]) / 255.0
    half = np.array([g.robot_length_m, g.robot_width_m, g.robot_height_m]) / 2.0
    for x, y, th in robots:
        c, s = np.cos(th), np.sin(th)
        mat = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        _add_geom(mujoco, scene, gt.mjGEOM_BOX, half, [x, y, half[2]], mat, blue, 0.2, 0.2)
        _add_geom(
            mujoco,
            scene,
            gt.mjGEOM_CYLINDER,
            [0.025, 0.001, 0.0],
            [x, y, g.robot_height_m + 0.001],
            mat,
            grey,
        )
    z = hose_heights(state)
    pts = np.column_stack([hose, z])
    r = g.hose_diameter_m / 2.0
    for a, b in itertools.pairwise(pts):
        if scene.ngeom >= scene.maxgeom:  # pragma: no cover
            raise ConfigError("render_mujoco: the scene's geom buffer is full")
        geom = scene.geoms[scene.ngeom]
        mujoco.mjv_initGeom(
            geom,
            gt.mjGEOM_CAPSULE,
            np.zeros(3),
            np.zeros(3),
            np.eye(3).ravel(),
            dark.astype(np.float32),
        )
        mujoco.mjv_connector(geom, gt.mjGEOM_CAPSULE, r, a, b)
        geom.specular = 0.2
        geom.shininess = 0.2
        scene.ngeom += 1
    img = renderer.render()
    noise = gen.normal(0.0, _NOISE_SIGMA, img.shape)
    return np.clip(img + noise + 0.5, 0, 255).astype(np.uint8)
