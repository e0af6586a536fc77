"""Type stubs of the compiled core ``gzmp._gzmp`` (checked by ``stubtest``)."""

import os
from collections.abc import Callable, Mapping, Sequence
from typing import Any, ClassVar, Final, Literal, TypedDict, final

import numpy as np
from numpy.typing import ArrayLike, NDArray

from gzmp.footsteps import Footsteps, FootTrajectories, Retarget

__all__ = [
    "MAX_PREVIEW_STEPS",
    "ControlOutput",
    "Controller",
    "FootTarget",
    "Gains",
    "Generator",
    "Model",
    "PatternSample",
    "Plan",
    "Robot",
    "Simulator",
    "Targets",
    "Trajectory",
    "Walker",
    "__version__",
    "_panic_for_tests",
    "controller_defaults",
    "defaults",
    "min_jerk",
    "predict_momentum",
    "resolve_path",
    "run_walk",
    "support_polygon",
    "walk_channels",
]

__version__: Final[str]
MAX_PREVIEW_STEPS: Final[int]

_F64 = NDArray[np.float64]

@final
class Gains:
    """Solved gains of a generator: Riccati solution, feedback and preview gains."""

    @property
    def riccati(self) -> _F64:
        """Riccati solution P̃ of the augmented system, (2 + nx, 2 + nx)."""
    @property
    def k_e(self) -> _F64:
        """Integral gain K_e on the ZMP error sum, (nu, 2)."""
    @property
    def k_x(self) -> _F64:
        """State feedback gain K_x, (nu, nx)."""
    @property
    def preview(self) -> _F64:
        """Preview gains G(1..n), (n, nu, 2); G(1) = −K_e. n = N_L; for an infinite preview
        n is where the rest of the sequence falls below 2⁻⁵⁶ of the whole, and G(n) carries
        that rest (so a reference held from k+n on is previewed exactly)."""
    @property
    def a(self) -> _F64:
        """Pattern system matrix A, (nx, nx)."""
    @property
    def b(self) -> _F64:
        """Pattern input matrix B, (nx, nu)."""
    @property
    def c(self) -> _F64:
        """Output (ZMP) matrix C, (2, nx)."""
    @property
    def residual(self) -> float:
        """Relative Riccati residual ‖F(P̃) − P̃‖_F / ‖P̃‖_F."""
    @property
    def spectral_radius(self) -> float:
        """Spectral radius of the augmented closed loop Ã − B̃K̃ (< 1)."""
    @property
    def iterations(self) -> int:
        """Riccati iterations taken (doubling plus Newton steps)."""

@final
class Trajectory:
    """A generated walking pattern: N samples at period dt."""

    @property
    def time(self) -> _F64:
        """Sample times k·dt, (N,) [s]."""
    @property
    def state(self) -> _F64:
        """Pattern state X(k), (N, nx)."""
    @property
    def com(self) -> _F64:
        """COM position r, (N, 2) [m]."""
    @property
    def com_vel(self) -> _F64:
        """COM velocity ṙ, (N, 2) [m/s]."""
    @property
    def com_acc(self) -> _F64:
        """COM acceleration r̈, (N, 2) [m/s²]."""
    @property
    def ham(self) -> _F64:
        """Horizontal angular momentum about the COM H, (N, 2) [kg·m²/s]; zeros for table-cart."""
    @property
    def ham_rate(self) -> _F64:
        """Its rate Ḣ, (N, 2) [kg·m²/s²]; zeros for table-cart."""
    @property
    def zmp(self) -> _F64:
        """Pattern ZMP p = C X + d, (N, 2) [m]."""
    @property
    def zmp_ref(self) -> _F64:
        """Reference ZMP p_d, (N, 2) [m]."""
    @property
    def zmp_offset(self) -> _F64:
        """Known output offset d, (N, 2) [m]."""
    @property
    def error_sum(self) -> _F64:
        """ZMP error sum after each sample, (N, 2) [m]."""
    @property
    def input(self) -> _F64:
        """Input U(k): jerk (and Ḧ for the general model), (N, nu)."""
    @property
    def dt(self) -> float:
        """Sampling period [s]."""
    @property
    def model(self) -> str:
        """ "table_cart" or "general"."""
    def __len__(self) -> int: ...

@final
class PatternSample:
    """One online pattern sample: X(k), p(k) and what produced them."""

    @property
    def index(self) -> int:
        """Sample index k since the last reset."""
    @property
    def time(self) -> float:
        """k·dt [s]."""
    @property
    def state(self) -> _F64:
        """Pattern state X(k), (nx,)."""
    @property
    def com(self) -> _F64:
        """COM position, (2,) [m]."""
    @property
    def com_vel(self) -> _F64:
        """COM velocity, (2,) [m/s]."""
    @property
    def com_acc(self) -> _F64:
        """COM acceleration, (2,) [m/s²]."""
    @property
    def ham(self) -> _F64:
        """Horizontal angular momentum H, (2,) [kg·m²/s]; zeros for table-cart."""
    @property
    def ham_rate(self) -> _F64:
        """Ḣ, (2,) [kg·m²/s²]; zeros for table-cart."""
    @property
    def zmp(self) -> _F64:
        """Pattern ZMP C X(k) + d(k), (2,) [m]."""
    @property
    def zmp_ref(self) -> _F64:
        """Reference p_d(k), (2,) [m]."""
    @property
    def zmp_offset(self) -> _F64:
        """Known offset d(k), (2,) [m]."""
    @property
    def zmp_feedback(self) -> _F64:
        """ZMP used in the integral term (measured, when given), (2,) [m]."""
    @property
    def error_sum(self) -> _F64:
        """Error sum after this sample, (2,) [m]."""
    @property
    def input(self) -> _F64:
        """Input U(k), (nu,)."""

@final
class Generator:
    """ZMP preview-control pattern generator.

    ``model="table_cart"``: Kajita's cart model, state X = (r, ṙ, r̈), input jerk.
    ``model="general"``: Park & Youm's model, X = (r, ṙ, H, r̈, Ḣ), input (jerk, Ḧ), output
    p = r − (z_c/g) r̈ + S Ḣ/(M g), for which ``mass`` M [kg] — the robot's — is required.
    Every block is 2-D (x, y).

    Weights: ``q_e`` on the ZMP error (scalar or (2, 2), default I), ``r`` on the input
    increment (scalar or (nu, nu), default 10⁻⁶ I), ``q_x`` on ΔX ((nx, nx); default 0 for
    table-cart and diag{0, 0, λ_H I, 0, 0} for general). ``preview_steps`` defaults to
    two 1 s walking steps, round(2 s / dt); ``preview_steps=None`` previews to the end of the
    reference and beyond (N_L → ∞, the reference held at its last value). Gains are solved
    once per configuration and cached, so building another generator with the same settings
    is cheap. ``run`` costs O(N) whatever N_L (a backward recursion of the preview sums);
    ``step`` sums its window directly.
    """

    def __new__(
        cls,
        model: str = "general",
        *,
        dt: float | None = None,
        com_height: float | None = None,
        preview_steps: int | None = ...,
        q_e: ArrayLike | None = None,
        r: ArrayLike | None = None,
        gravity: float | None = None,
        mass: float | None = None,
        lambda_h: float | None = None,
        q_x: ArrayLike | None = None,
    ) -> Generator:
        """Unset settings are ``gzmp.defaults()["generator"]``'s (the paper's: dt 5 ms,
        z_c 0.3 m, g 9.81 m/s², λ_H 10)."""
    @property
    def gains(self) -> Gains:
        """The solved gains (shared by every generator with the same settings)."""
    @property
    def model(self) -> str:
        """ "table_cart" or "general"."""
    @property
    def dt(self) -> float:
        """Sampling period Δt [s]."""
    @property
    def com_height(self) -> float:
        """COM height z_c [m]."""
    @property
    def gravity(self) -> float:
        """Gravity g [m/s²]."""
    @property
    def mass(self) -> float | None:
        """Total mass M [kg] (used by the general model; None for a table-cart generator made
        without one)."""
    @property
    def lambda_h(self) -> float:
        """λ_H of the general model's shorthand Q_x (ignored when q_x is given)."""
    @property
    def preview_steps(self) -> int | None:
        """Preview horizon N_L [samples]; None for an infinite preview."""
    @property
    def q_e(self) -> _F64:
        """ZMP-error weight Q_e, (2, 2)."""
    @property
    def q_x(self) -> _F64:
        """Weight on ΔX actually used, (nx, nx)."""
    @property
    def r(self) -> _F64:
        """Input weight R, (nu, nu)."""
    @property
    def nx(self) -> int:
        """State dimension nx (6 table-cart, 10 general)."""
    @property
    def nu(self) -> int:
        """Input dimension nu (2 table-cart, 4 general)."""
    @property
    def state_names(self) -> list[str]:
        """Names of the state components, in order."""
    def run(self, zmp_ref: ArrayLike, zmp_offset: ArrayLike | None = None) -> Trajectory:
        """Runs the generator over a whole reference, from rest at X(0) = [zmp_ref[0], 0, …].

        ``zmp_ref`` and ``zmp_offset`` (the known term d of p = C X + d) are (N, 2) [m]; both
        are held at their last sample past the end. The online state is not touched; the GIL
        is released while it runs.
        """
    def reset(
        self,
        state: ArrayLike | None = None,
        *,
        com: ArrayLike | None = None,
        error_sum: ArrayLike | None = None,
        clear_queue: bool = True,
    ) -> None:
        """Resets the online state: pattern state (default: at rest at ``com``, or at the
        origin), error sum (default 0), sample index 0; drops the queue unless
        ``clear_queue=False``."""
    def push(self, zmp_ref: ArrayLike, zmp_offset: ArrayLike | None = None) -> None:
        """Appends references ((N, 2) or (2,) [m]) and optional known offsets d."""
    def replace(self, ahead: int, zmp_ref: ArrayLike, zmp_offset: ArrayLike | None = None) -> None:
        """Overwrites the queue from ``ahead`` samples on (0 = the sample the next step uses),
        appending past its end: replanning the future without touching the past."""
    def truncate(self, keep: int) -> None:
        """Drops queued samples beyond the first ``keep``."""
    def step(self, measured_zmp: ArrayLike | None = None) -> PatternSample:
        """One tick: consumes the next queued reference, returns the pattern sample X(k), p(k)
        and advances. ``measured_zmp`` ((2,) [m]) replaces C X(k) + d(k) in the integral
        term (the paper's walking-stabilizer mode); a non-finite one is refused and the state
        is left unchanged."""
    @property
    def pending(self) -> int:
        """Samples queued, including the one the next step consumes."""
    @property
    def index(self) -> int:
        """Samples stepped since the last reset."""
    @property
    def state(self) -> _F64:
        """Current pattern state X(k), (nx,)."""
    @property
    def error_sum(self) -> _F64:
        """Current ZMP error sum Σ (p − p_d), (2,) [m]."""
    @property
    def queued_zmp_ref(self) -> _F64:
        """Queued references from the next sample on, (pending, 2) [m]."""
    def copy(self) -> Generator:
        """A generator with the same gains and a copy of the online state."""
    def __copy__(self) -> Generator: ...

@final
class Model:
    """A rigid-body tree loaded from URDF, with Pinocchio's conventions.

    q = [x, y, z, qx, qy, qz, qw, joints…] for a floating base (continuous joints take
    (cos θ, sin θ)); v = [base linear, base angular in the base frame, joint rates]. Every
    per-state method also takes a batch — q (B, nq), v (B, nv), … — and returns (B, …),
    computed in one call with the GIL released; ``out=`` writes into a preallocated float64
    C-contiguous array instead of allocating. A quaternion (or cos/sin pair) must have unit
    norm within 1e-6; it is normalized, anything farther is refused.
    """

    @staticmethod
    def from_urdf(
        path: str | os.PathLike[str],
        floating_base: bool = True,
        gravity: ArrayLike | None = None,
        *,
        package_dirs: Sequence[str | os.PathLike[str]] | None = None,
        strict: bool = False,
        locked_joints: Sequence[str] | Mapping[str, float] | None = None,
        reference: ArrayLike | None = None,
    ) -> Model:
        """Loads a URDF file (fixed joints merged; links kept as frames). ``gravity`` (3,)
        defaults to (0, 0, −9.81) m/s². Questionable inertias load with a
        :class:`gzmp.ModelWarning` (listed in ``warnings``; ``strict=True`` refuses them).
        Collision meshes (STL, OBJ, DAE) become convex hulls; ``package_dirs`` are searched for
        ``package://`` and relative filenames (then ``ROS_PACKAGE_PATH``, then the folders
        above the file); a mesh not found is a warning. ``locked_joints`` and ``reference``:
        as :meth:`reduced`."""
    @staticmethod
    def from_urdf_string(
        xml: str,
        floating_base: bool = True,
        gravity: ArrayLike | None = None,
        *,
        package_dirs: Sequence[str | os.PathLike[str]] | None = None,
        strict: bool = False,
        locked_joints: Sequence[str] | Mapping[str, float] | None = None,
        reference: ArrayLike | None = None,
    ) -> Model:
        """Parses a URDF document given as text (options as :meth:`from_urdf`; relative mesh
        filenames are looked up in ``package_dirs`` only)."""
    def reduced(
        self,
        locked_joints: Sequence[str] | Mapping[str, float],
        q_reference: ArrayLike | None = None,
    ) -> Model:
        """The model with ``locked_joints`` fixed (Pinocchio's ``buildReducedModel``): names
        locked at their values in ``q_reference`` (the full model's q, (nq,); default neutral),
        or a mapping name → value (angle [rad] or offset [m]) written over it. Locked bodies are
        merged into their parents; frames and collision shapes are kept; "root_joint" welds
        the base to the world."""
    def read_srdf(self, path: str | os.PathLike[str]) -> dict[str, Any]:
        """An SRDF for this model, read as Pinocchio's ``loadReferenceConfigurations`` and
        ``loadRotorParameters`` do: ``configurations`` {name: q (nq,)}, ``armature`` {joint:
        rotor inertia × gear ratio² [kg·m²]}, ``name`` and ``notes`` (what was read past)."""
    @property
    def warnings(self) -> list[str]:
        """What the loader tolerated, one message each naming the link or joint: questionable
        inertias, collision meshes not loaded or dropped, repeated elements, limits read as
        none."""
    @property
    def name(self) -> str:
        """Robot name from the URDF."""
    @property
    def nq(self) -> int:
        """Configuration size."""
    @property
    def nv(self) -> int:
        """Velocity size."""
    @property
    def mass(self) -> float:
        """Total mass of the moving bodies [kg] (a fixed base's root link is not counted)."""
    @property
    def floating_base(self) -> bool:
        """True when the root is a free flyer."""
    @property
    def gravity_vector(self) -> _F64:
        """Gravity in the world frame, (3,) [m/s²]."""
    @property
    def joint_names(self) -> list[str]:
        """Moving joints in order, without the free-flyer root."""
    @property
    def body_names(self) -> list[str]:
        """Bodies in order (the rows of ``f_ext``), named by their first URDF link."""
    @property
    def body_parents(self) -> list[int]:
        """Parent of each body as an index into ``body_names`` (-1 for the root)."""
    @property
    def frame_bodies(self) -> list[int]:
        """Body each frame is attached to, as an index into ``body_names`` (-1: the world)."""
    @property
    def frame_names(self) -> list[str]:
        """Every URDF link, usable as a frame name."""
    @property
    def lower_limits(self) -> _F64:
        """Lower position limits of the moving joints, (n_joints,) (−inf when absent)."""
    @property
    def upper_limits(self) -> _F64:
        """Upper position limits of the moving joints, (n_joints,) (inf when absent)."""
    @property
    def armature(self) -> _F64:
        """Reflected rotor inertia of each joint, (n_joints,) [kg·m² or kg]."""
    @property
    def effort_limits(self) -> _F64:
        """Effort limits of the moving joints, (n_joints,) [N·m or N] (inf when absent)."""
    def neutral(self) -> _F64:
        """The neutral configuration, (nq,)."""
    def random_configuration(self, seed: int | None = None) -> _F64:
        """A random configuration within the joint limits (seeded when ``seed`` is given)."""
    def integrate(
        self, q: ArrayLike, v: ArrayLike, dt: float = 1.0, *, out: _F64 | None = None
    ) -> _F64:
        """q ⊕ v·dt on the configuration manifold (SE(3) exponential for the free flyer)."""
    def difference(self, q0: ArrayLike, q1: ArrayLike, *, out: _F64 | None = None) -> _F64:
        """The tangent v with q0 ⊕ v = q1, (nv,)."""
    def rnea(
        self,
        q: ArrayLike,
        v: ArrayLike,
        a: ArrayLike,
        f_ext: ArrayLike | None = None,
        *,
        out: _F64 | None = None,
    ) -> _F64:
        """Inverse dynamics τ = M a + C v + g − Σ Jᵀ f_ext, (nv,). ``f_ext``: wrenches
        [force; torque] per body in the body frame, (n_bodies, 6) or (B, n_bodies, 6)."""
    def aba(
        self,
        q: ArrayLike,
        v: ArrayLike,
        tau: ArrayLike,
        f_ext: ArrayLike | None = None,
        *,
        out: _F64 | None = None,
    ) -> _F64:
        """Forward dynamics q̈ = M⁻¹ (τ − C v − g + Σ Jᵀ f_ext), (nv,)."""
    def crba(self, q: ArrayLike, *, out: _F64 | None = None) -> _F64:
        """Joint-space mass matrix M(q), (nv, nv), both triangles."""
    def nonlinear_effects(self, q: ArrayLike, v: ArrayLike, *, out: _F64 | None = None) -> _F64:
        """C(q, v) v + g(q), (nv,)."""
    def gravity(self, q: ArrayLike, *, out: _F64 | None = None) -> _F64:
        """Generalized gravity g(q), (nv,)."""
    def center_of_mass(self, q: ArrayLike, *, out: _F64 | None = None) -> _F64:
        """Centre of mass in the world frame, (3,) [m]."""
    def com_velocity(self, q: ArrayLike, v: ArrayLike, *, out: _F64 | None = None) -> _F64:
        """COM velocity, (3,) [m/s]."""
    def com_jacobian(self, q: ArrayLike, *, out: _F64 | None = None) -> _F64:
        """COM Jacobian J_c with ċ = J_c v, (3, nv)."""
    def centroidal_momentum(self, q: ArrayLike, v: ArrayLike, *, out: _F64 | None = None) -> _F64:
        """h = [linear; angular about the COM], world-aligned axes, (6,); the paper's HAM is
        h[3:5]."""
    def centroidal_map(self, q: ArrayLike, *, out: _F64 | None = None) -> _F64:
        """Centroidal momentum matrix A_g with h = A_g v, (6, nv)."""
    def centroidal_map_dot_v(self, q: ArrayLike, v: ArrayLike, *, out: _F64 | None = None) -> _F64:
        """Ȧ_g v, the rate of h at velocity v with zero acceleration, (6,)."""
    def frame_placement(self, q: ArrayLike, name: str, *, out: _F64 | None = None) -> _F64:
        """World ← frame placement as a 4×4 homogeneous matrix."""
    def frame_velocity(
        self,
        q: ArrayLike,
        v: ArrayLike,
        name: str,
        reference: str = "local_world_aligned",
        *,
        out: _F64 | None = None,
    ) -> _F64:
        """Spatial velocity [linear; angular] of a frame; ``reference`` is "local",
        "local_world_aligned" or "world" (Pinocchio's ReferenceFrame), (6,)."""
    def frame_jacobian(
        self,
        q: ArrayLike,
        name: str,
        reference: str = "local_world_aligned",
        *,
        out: _F64 | None = None,
    ) -> _F64:
        """Frame Jacobian, (6, nv)."""
    def frame_classical_acceleration(
        self,
        q: ArrayLike,
        v: ArrayLike,
        a: ArrayLike,
        name: str,
        reference: str = "local_world_aligned",
        *,
        out: _F64 | None = None,
    ) -> _F64:
        """Classical acceleration of a frame (spatial acceleration plus ω × v in its linear
        part); with a = 0 this is J̇ v, (6,)."""

class _SoleRequired(TypedDict):
    frame: str
    size: ArrayLike

class _Sole(_SoleRequired, total=False):
    """A box sole for ``Simulator(feet=[...])`` (a dict): its bottom-face centre at
    ``offset`` (3,) [m] (default 0) in the link or frame ``frame``, axes those of the frame,
    ``size`` = [length (x), width (y)] or [length, width, height (z, default 0.02)] [m]."""

    offset: ArrayLike

@final
class Simulator:
    """A rapier3d-f64 simulation of a floating-base model on flat ground.

    One reduced-coordinate multibody with a free root, colliders with zero density (masses
    come from the model), a ground half-space, Coulomb friction; self-contacts are off.
    Joint torques go in as generalized forces, optionally with a joint PD solved implicitly
    inside the step (stable at any gain, like MuJoCo's position actuators); q, v come out in
    gzmp's (Pinocchio's) convention; the contacts and the measured ZMP come from the solver's
    contact impulses.

    ``feet`` lists the feet reported in ``contacts``, in that order: a link name (its URDF
    collision shapes) or a sole box (a dict, ``_Sole``), which replaces the URDF shapes of the
    body its frame is on. Without ``feet`` nothing is reported per foot (the total contact and the
    ZMP still are); no foot is guessed from link names. ``collisions``: ``"all"`` — every
    other URDF collision shape collides with the ground — or ``"none"`` (only the feet; the
    fast choice for walks). ``armature``: rotor inertia reflected on each joint, a scalar or
    (n_joints,) [kg·m²]. ``effort_limit``: what a step does with a joint torque beyond the
    URDF effort limit (``Model.effort_limits``): ``"clamp"`` it (counted in
    ``clamp_counts``), raise an ``"error"``, or ``"ignore"`` the limit.
    """

    def __new__(
        cls,
        model: Model,
        *,
        dt: float | None = None,
        iterations: int | None = None,
        friction: float | None = None,
        restitution: float | None = None,
        contact_frequency: float | None = None,
        contact_damping_ratio: float | None = None,
        gravity: ArrayLike | None = None,
        feet: Sequence[str | _Sole] | None = None,
        collisions: Literal["all", "none"] | None = None,
        armature: ArrayLike | None = None,
        effort_limit: Literal["clamp", "error", "ignore"] | None = None,
        ground: bool | None = None,
    ) -> Simulator:
        """Unset settings are ``gzmp.defaults()["simulator"]``'s (dt 1 ms, 4 solver
        iterations, friction 1, restitution 0, contact softness 30 Hz / ζ 10, the model's
        gravity, every URDF collision shape, effort limits clamped, a ground)."""
    def reset(self, q: ArrayLike, v: ArrayLike | None = None) -> None:
        """Sets the state (q normalized by the unit-norm rule; v = 0 by default); time 0."""
    def step(
        self,
        tau: ArrayLike | None = None,
        q_target: ArrayLike | None = None,
        v_target: ArrayLike | None = None,
        kp: ArrayLike | None = None,
        kd: ArrayLike | None = None,
    ) -> None:
        """One step with joint torques ``tau`` (n_joints,) in ``joint_names`` order [N·m]
        (default 0) plus the joint PD kp (q_target − q) + kd (v_target − v), its spring and
        damper solved inside the step (backward Euler with the dynamics and the contacts), so
        any kp, kd ≥ 0 is stable. ``kp``, ``kd``: scalars or (n_joints,); ``q_target`` is
        needed when kp > 0; ``v_target`` defaults to 0. A joint whose torque estimate at the
        start of the step exceeds its effort limit gets ± the limit for that step (no spring or
        damper) under ``effort_limit="clamp"``."""
    @property
    def q(self) -> _F64:
        """Configuration (nq,)."""
    @property
    def v(self) -> _F64:
        """Velocity (nv,): base linear and angular in the base frame, then joint rates."""
    @property
    def time(self) -> float:
        """Simulated time [s]."""
    @property
    def steps(self) -> int:
        """Steps since the last reset."""
    @property
    def dt(self) -> float:
        """Time step [s]."""
    @property
    def feet(self) -> list[str]:
        """The feet's names (a link's, or a sole's frame), the keys of ``contacts``."""
    @property
    def joint_names(self) -> list[str]:
        """Actuated joints, the order of ``tau``."""
    @property
    def applied_torque(self) -> _F64:
        """The joint torques that acted during the last step, PD and effort clamping included,
        (n_joints,) [N·m]: exact with 1 solver iteration; with more, the PD part interpolates
        the states inside the step linearly. Zeros before the first step."""
    @property
    def clamped(self) -> NDArray[np.bool_]:
        """Joints clamped to their effort limit in the last step, (n_joints,)."""
    @property
    def clamp_counts(self) -> NDArray[np.uint64]:
        """Steps in which each joint was clamped since the last reset, (n_joints,)."""
    @property
    def contacts(self) -> dict[str, dict[str, Any]]:
        """Per foot: ``force`` (3,) [N] on the robot, ``moment`` (3,) [N·m] about the CoP,
        ``cop`` (3,) [m] (NaN when not in contact), ``in_contact``, ``points``."""
    @property
    def total_contact(self) -> dict[str, Any]:
        """Every robot–ground contact together, same keys as a foot."""
    @property
    def zmp(self) -> _F64:
        """Measured ZMP: the CoP of all ground contacts, (3,) [m]; NaN when airborne."""
    @property
    def external_force(self) -> _F64:
        """External force applied during the last step (pushes, disturbance), (3,) [N]."""
    def apply_force(
        self,
        link: str,
        force: ArrayLike,
        point: ArrayLike | None = None,
        *,
        start: float | None = None,
        duration: float = ...,
    ) -> None:
        """Applies ``force`` (3,) [N, world] at ``point`` (3,) [m, body frame of ``link``] from
        ``start`` [s] (default: now) for ``duration`` [s] (default: forever)."""
    def set_random_disturbance(
        self,
        amplitude: float = 8.0,
        period: float = 0.005,
        probability: float = 0.5,
        seed: int = 0,
        link: str | None = None,
        point: ArrayLike | None = None,
    ) -> None:
        """The paper's footnote-4 disturbance: every ``period``, with ``probability``, a new
        horizontal force amplitude·(U[−1,1], U[−1,1], 0) N on ``link`` (default: the root)."""
    def clear_disturbances(self) -> None:
        """Removes every push and the random disturbance."""
    def run(
        self,
        controller: Callable[[float, _F64, _F64], ArrayLike | dict[str, ArrayLike]],
        duration: float,
    ) -> dict[str, NDArray[Any]]:
        """Calls ``controller(t, q, v)`` every step for ``duration`` [s]; it returns tau, or a
        dict of ``step``'s arguments (``tau``, ``q_target``, ``v_target``, ``kp``, ``kd``).
        Returns the log: time, q, v, tau (what acted: ``applied_torque``), clamped, zmp,
        total_force, foot_force, foot_cop, in_contact, external_force (one row per step, the
        state after it)."""

@final
class Robot:
    """A robot ready to walk: a floating-base :class:`Model` plus its two soles (the link or
    frame of each, z up and forward along ``sole_forward`` — the angle [rad] about z from x,
    default 0 — when the foot is flat; a frame is added at each sole centre when
    ``sole_offset`` is given, (3,) for both soles or (2, 3) [m]), their box ``sole_size``
    (length, width) [m] (unset: the bottom face of the feet's collision geometry, and its
    centre the offset), the ``base`` link (orientation task, pushes; default the root), a
    ``reference`` configuration (nq,) of the model (an SRDF's, :meth:`Model.read_srdf`) whose
    joint values are the posture's defaults (clamped into the limits, noted), a nominal
    ``posture`` {joint: value [rad or m]} over it (joints named by neither at 0, clamped; when
    neither names a leg joint, the legs are crouched to the walking COM height), the
    ``locked_joints`` held at their posture value, the walking ``com_height`` [m] (default: the
    posture's, at most 0.06 leg lengths below the straight legs'), and the joints' reflected
    rotor inertia: ``armature`` on every joint, ``joint_armature`` {joint: value} [kg·m²]. The
    root is turned so that the soles' mean frame is the walking frame (x forward, z up),
    whatever the base link's axes. Names that do not exist, a foot under the base, sole frames
    not pointing up or not the same way, or the left foot not to the left raise
    ``InvalidArgumentError`` naming the key. ``gzmp.robots`` loads packaged descriptions and
    finds SRDFs."""

    def __new__(
        cls,
        model: Model,
        *,
        left_foot: str,
        right_foot: str,
        sole_size: ArrayLike | None = None,
        sole_offset: ArrayLike | None = None,
        base: str | None = None,
        posture: dict[str, float] | None = None,
        locked_joints: list[str] | None = None,
        com_height: float | None = None,
        armature: float = 0.0,
        joint_armature: dict[str, float] | None = None,
        name: str | None = None,
        reference: ArrayLike | None = None,
        sole_forward: float = 0.0,
    ) -> Robot: ...
    @property
    def name(self) -> str:
        """Label."""
    @property
    def model(self) -> Model:
        """The model walked (reduced by the locked joints, with the sole-centre frames)."""
    @property
    def mass(self) -> float:
        """Total mass [kg]."""
    @property
    def gravity(self) -> float:
        """Gravity's magnitude [m/s²]."""
    @property
    def sole_frames(self) -> tuple[str, str]:
        """The left and right sole-centre frames in ``model``."""
    @property
    def feet(self) -> tuple[str, str]:
        """The links or frames the description named as feet."""
    @property
    def foot_links(self) -> tuple[str, str]:
        """The links of the bodies the feet move with."""
    @property
    def sole_size(self) -> tuple[float, float]:
        """Sole box (length, width) [m] (given, or derived from the feet's geometry)."""
    @property
    def sole_offset(self) -> tuple[list[float], list[float]]:
        """The sole centres in the named foot frames, (left, right), (3,) each [m]."""
    @property
    def base(self) -> str:
        """The base frame."""
    @property
    def base_link(self) -> str:
        """The link of the base frame's body (pushes act on it)."""
    @property
    def posture(self) -> NDArray[np.float64]:
        """Nominal configuration (nq,): the root at the origin, turned into the walking frame
        (the soles flat and along x)."""
    @property
    def posture_source(self) -> str:
        """Where the posture came from: "given", "reference" or "crouch"."""
    @property
    def locked_joints(self) -> dict[str, float]:
        """Locked joints and their values."""
    @property
    def com_height(self) -> float:
        """Walking COM height above the soles [m]."""
    @property
    def nominal_com_height(self) -> float:
        """COM height above the soles at the nominal posture [m]."""
    @property
    def step_width(self) -> float:
        """Lateral distance between the sole centres at the nominal posture [m]."""
    @property
    def leg_length(self) -> float:
        """Height of the hip above the sole with straight legs [m]."""
    @property
    def straight_com_height(self) -> float:
        """COM height above the soles with straight legs [m]."""
    @property
    def legs(self) -> tuple[list[tuple[str, str]], list[tuple[str, str]]]:
        """The legs (left, right), hip first: (joint, role) with roles "hip yaw", "hip roll",
        "hip pitch", "knee", "ankle pitch", "ankle roll" or "leg joint"."""
    @property
    def notes(self) -> list[str]:
        """What was derived or tolerated building the robot (the crouch, clamped values)."""
    def default_gait(
        self, single_support: float = 0.85, double_support: float = 0.15
    ) -> dict[str, float]:
        """The default walk (stride, step_width, swing_height [m]) for steps of
        ``single_support`` + ``double_support`` [s], checked on the key poses of a walk; raises
        ``InvalidArgumentError`` naming the setting to change when none reaches."""

@final
class Plan:
    """A walk as footholds and times — the one plan type of gzmp — and everything computed from
    them, once, in Rust (``rust/src/plan``): the ZMP reference, both soles' trajectories,
    swings retargeted in the air, the support polygons, replans.

    Footsteps k = 0..K-1 (``footsteps()``, a :class:`gzmp.footsteps.Footsteps`): k = 0 and 1
    are the initial feet (k = 0 the first to lift; touchdown 0, lift-off NaN), every later one
    a step that swings the foot of footstep k − 2 while k − 1 supports; sides alternate, +1
    left / −1 right. World frame x forward, y left, z up; SI units; yaw unwrapped.

    ZMP reference (Kajita's, piecewise linear): at the stance centre at the start; over the last
    ``double_support`` seconds before the first lift-off it moves to the first support foot; in
    single support it sits at the support foot; a double support of the nominal length moves it
    linearly from the old to the new support foot; a longer one is a stop (to the feet's
    midpoint within ``double_support``, rest, and back in the last ``double_support``
    seconds); after the last touchdown it moves to the final feet's midpoint and rests for
    ``end_duration``. Swings: x, y and yaw along the minimum-jerk quintic, z along
    ``swing_height · 64 τ³ (1 − τ)³``; a swing retargeted at t_r follows the old one re-timed by
    φ(t) = t_r + s + c s³ (s = t − t_r) plus a minimum-jerk correction to the new foothold
    (position, velocity and acceleration continuous at t_r, zero at touchdown).

    Samples are t_k = k · dt, k = 0..N-1, N = round(duration / dt); a swing runs over
    [lift-off − 1 ns, touchdown − 1 ns). Built by :meth:`gzmp.FootstepPlan.plan` (the
    parametric walk), :func:`gzmp.planning.plan_to_target`, :meth:`from_footholds`, or from
    arrays (``Footsteps``' fields) with the timing and geometry as keywords. Immutable
    (:meth:`replanned` and :meth:`replace` return new plans); picklable; :meth:`to_dict` /
    :meth:`from_dict` for JSON. Bad input raises :class:`gzmp.errors.InvalidArgumentError`
    naming the argument; a replan that cannot be taken :class:`gzmp.errors.ReplanError`.
    """

    MAX_SAMPLES: ClassVar[int]
    """Most samples a plan is cut into (400 MB per (N, 2) float64 array)."""

    def __new__(
        cls,
        position: ArrayLike,
        yaw: ArrayLike,
        side: ArrayLike,
        time: ArrayLike,
        liftoff: ArrayLike,
        *,
        retargets: Sequence[Retarget | Mapping[str, Any]] | None = None,
        single_support: float,
        double_support: float,
        start_duration: float,
        end_duration: float,
        swing_height: float,
        foot_length: float,
        foot_width: float,
        step_width: float,
        stride: float,
    ) -> Plan:
        """Footholds ``position`` (K, 2) [m], ``yaw`` (K,) [rad], ``side`` (K,) ±1, touchdown
        ``time`` (K,) [s] and ``liftoff`` (K,) [s] (NaN for the two initial feet), the swings
        ``retargets`` changed in the air (in time order), and the timing and geometry:
        ``single_support`` [s] (nominal swing, of steps a replan adds), ``double_support`` [s]
        (the ZMP's transfer time), ``start_duration`` [s] (standing before a walk restarts),
        ``end_duration`` [s], ``swing_height`` [m], ``foot_length`` and ``foot_width`` [m] (the
        sole box), ``step_width`` [m] and ``stride`` [m] (≥ 0; the nominal stance width and
        cruise step of footstep planners). Checked: finite, sides alternating, each step lifting
        off after the previous touchdown and landing after it lifts off."""
    @staticmethod
    def from_footholds(
        left: ArrayLike,
        right: ArrayLike,
        footholds: ArrayLike,
        *,
        first_swing: Literal["left", "right"],
        first_liftoff: float | None = None,
        single_support: float,
        double_support: float,
        start_duration: float,
        end_duration: float,
        swing_height: float,
        foot_length: float,
        foot_width: float,
        step_width: float,
        stride: float,
    ) -> Plan:
        """A walk from the initial feet ``left``, ``right`` ``[x, y, yaw]`` through
        ``footholds`` (M, 3) ``[x, y, yaw]`` — the first of the foot ``first_swing``, sides
        alternating — at the nominal timing: step i lifts off at ``first_liftoff + i ·
        (single_support + double_support)`` (default ``start_duration``) and lands
        ``single_support`` later."""
    def replace(
        self,
        *,
        single_support: float = ...,
        double_support: float = ...,
        start_duration: float = ...,
        end_duration: float = ...,
        swing_height: float = ...,
        foot_length: float = ...,
        foot_width: float = ...,
        step_width: float = ...,
        stride: float = ...,
    ) -> Plan:
        """This plan with the timing or geometry given changed (the footholds and their times
        kept)."""
    @property
    def single_support(self) -> float:
        """[s] nominal swing time (of the steps a replan adds)."""
    @property
    def double_support(self) -> float:
        """[s] the ZMP's transfer time; a longer double support is a stop."""
    @property
    def start_duration(self) -> float:
        """[s] standing before a walk (re)starts from rest."""
    @property
    def end_duration(self) -> float:
        """[s] standing after the last touchdown's double support."""
    @property
    def swing_height(self) -> float:
        """[m] swing apex."""
    @property
    def foot_length(self) -> float:
        """[m] sole box length."""
    @property
    def foot_width(self) -> float:
        """[m] sole box width."""
    @property
    def step_width(self) -> float:
        """[m] nominal stance width (of footstep planners)."""
    @property
    def stride(self) -> float:
        """[m] cruise step length (of footstep planners), ≥ 0."""
    @property
    def n_steps(self) -> int:
        """Steps: footsteps after the two initial feet."""
    @property
    def duration(self) -> float:
        """[s] last touchdown + ``double_support`` + ``end_duration``."""
    @property
    def steps(self) -> Footsteps:
        """The footholds (as :meth:`footsteps`)."""
    @property
    def retargets(self) -> tuple[Retarget, ...]:
        """The swings changed in the air, in time order."""
    def footsteps(self) -> Footsteps:
        """The footholds, initial feet first (fresh arrays)."""
    def samples(self, dt: float) -> int:
        """N = round(duration / dt) at period ``dt`` [s] (positive, at most the shortest
        nominal phase; N at most :attr:`MAX_SAMPLES`)."""
    def sample_times(self, dt: float) -> _F64:
        """(N,) [s] t_k = k · dt."""
    def zmp_reference(self, dt: float, start: int = 0) -> _F64:
        """(N − start, 2) [m] ZMP reference at t_k = k · dt, k = ``start``..N-1."""
    def swing_trajectories(self, dt: float, start: int = 0) -> FootTrajectories:
        """Both soles' position (·, 3) [m], velocity, acceleration, yaw [rad], yaw rate, yaw
        acceleration and contact at t_k = k · dt, k = ``start``..N-1 (z = 0 on the ground)."""
    def phases(self, dt: float) -> NDArray[np.str_]:
        """(N,) ``"left"`` / ``"right"`` (the foot standing alone) or ``"double"`` per sample."""
    def phase_at(self, t: float) -> tuple[int, int]:
        """``(newest, swinging)`` at ``t`` [s]: the newest footstep landed and the one in the air
        (-1 when both feet stand)."""
    def stance_at(self, t: float, min_swing_left: float = 0.0) -> dict[str, Any]:
        """What a replan at ``t`` [s] keeps: ``keep`` (footsteps 0..keep-1 stay), ``swinging``
        (the footstep in the air it retargets, or -1), ``support`` (the footstep a planner steps
        from), ``next_side`` (±1, the next foot to land on a new foothold) and ``liftoff`` [s]
        (of the first new step). A swing with less than ``min_swing_left`` [s] (and 1 ms) to go
        lands as planned and the new footholds follow it."""
    def support_polygon(self, t: float) -> _F64:
        """(V, 2) [m] counter-clockwise support polygon at ``t`` [s]: the support sole's box in
        single support, the hull of both in double support; the initial stance before 0, the
        final one after the end."""
    def support_polygons(self, t: ArrayLike) -> tuple[_F64, NDArray[np.int64]]:
        """The polygons at many times ``t`` (N,) [s] at once: a table (P, 8, 2) [m] of the
        distinct ones (NaN-padded, in order of appearance) and (N,) indices into it."""
    def replanned(
        self,
        t: float,
        poses: ArrayLike,
        sides: ArrayLike | None = None,
        *,
        touchdown: float | None = None,
        min_swing_left: float = 0.0,
    ) -> Plan:
        """This plan up to ``t`` [s], then the footholds ``poses`` (M, 3) ``[x, y, yaw]``,
        alternating from the next foot to land (:meth:`stance_at`; ``sides``, when given, must
        say the same). A swing in the air with at least ``min_swing_left`` [s] to go is
        retargeted to ``poses[0]``, its touchdown moved to ``touchdown`` when given (after
        ``t``, within 1.5 times what was left of it); otherwise it lands as planned and
        ``poses`` follow. New steps take the nominal timing from the next lift-off.
        :class:`~gzmp.errors.ReplanError` for a time outside the plan or before one of its
        retargets (plans are replanned forward in time), non-finite poses, sides that do not
        alternate, a bad touchdown or a swing left without a foothold."""
    def to_dict(self) -> dict[str, Any]:
        """The plan as JSON-ready data: ``footsteps`` (lists ``position``, ``yaw``, ``side``,
        ``time``, ``liftoff`` with None for the initial feet), ``retargets`` (dicts) and the
        timing and geometry; :meth:`from_dict` inverts it exactly."""
    @staticmethod
    def from_dict(data: Mapping[str, Any]) -> Plan:
        """The plan of :meth:`to_dict`'s data (unknown keys refused)."""
    def __reduce__(self) -> tuple[Any, tuple[dict[str, Any]]]: ...
    def __copy__(self) -> Plan: ...
    def __deepcopy__(self, memo: Any, /) -> Plan: ...
    def __eq__(self, value: object, /) -> bool: ...

def min_jerk(tau: ArrayLike) -> tuple[_F64, _F64, _F64]:
    """The minimum-jerk quintic s(τ) = τ³ (10 − 15 τ + 6 τ²) at ``tau`` (clamped to [0, 1]):
    ``(s, ds/dτ, d²s/dτ²)``, each of ``tau``'s shape — the one gzmp's plans use."""

def predict_momentum(
    robot: Robot,
    com: ArrayLike,
    left_position: ArrayLike,
    left_yaw: ArrayLike,
    right_position: ArrayLike,
    right_yaw: ArrayLike,
    dt: float,
    base_yaw: ArrayLike | None = None,
    q_guess: ArrayLike | None = None,
) -> dict[str, Any]:
    """The momentum along a plan: solves the stance tasks (two sole placements (N, 3) [m]
    with yaws (N,) [rad], COM (N, 3) [m], the base upright with ``base_yaw`` (default the mean
    foot yaw); the rest of the robot held at its posture) for q at every sample (Newton,
    warm-started), takes v by central differences, and returns q (N, nq), v (N, nv),
    h (N, 6), h_rate (N, 6), ham (N, 2), ham_rate (N, 2), zmp_offset (N, 2) = S Ḣ/(M g) [m],
    iterations (N,) and max_residual. A plan the robot cannot reach raises
    ``InvalidArgumentError`` naming the sample (time, step, the feet's phases), the binding
    joint limit and a setting to try, worded as the walk's reach check."""

def controller_defaults() -> dict[str, Any]:
    """The pattern controller's default settings: ``com``, ``ham``, ``swing``, ``base``,
    ``posture`` gains ``(kp, kv, ki)``, the task weights ``com_weight``, ``ham_weight``,
    ``swing_weight``, ``base_weight``, ``posture_weight`` (every joint), ``upper_body_weight``
    (the joints off the legs), ``contact_damping`` [1/s] and ``regularization``. The soles
    and the base are the robot's."""

def resolve_path(filename: str, package_dirs: list[str] | None = None) -> str:
    """``filename`` resolved as the URDF loader resolves meshes: ``package://NAME/…`` through
    ``package_dirs`` then ``ROS_PACKAGE_PATH``, ``file://`` and plain paths as they are;
    ``InvalidArgumentError`` says where it looked."""

def support_polygon(soles: ArrayLike, sole_size: tuple[float, float]) -> NDArray[np.float64]:
    """The convex hull (V, 2) [m], counter-clockwise, of the sole boxes ``soles`` (K, 3)
    [x, y, yaw] (K ≤ 2) of ``sole_size`` (length, width) [m] — the walk's own polygon code."""

@final
class FootTarget:
    """Where one sole must be: its frame's world placement, its twist and classical
    acceleration ([linear; angular], world-aligned axes at the sole centre), and whether it
    stands (a contact constraint) or swings (a task)."""

    def __new__(
        cls,
        position: ArrayLike,
        rotation: ArrayLike | None = None,
        velocity: ArrayLike | None = None,
        acceleration: ArrayLike | None = None,
        *,
        contact: bool,
    ) -> FootTarget:
        """``position`` (3,) [m], ``rotation`` (3, 3) (default identity; checked orthonormal),
        ``velocity`` and ``acceleration`` (6,) [m/s, rad/s; m/s², rad/s²] (default zero)."""
    @property
    def position(self) -> _F64:
        """Sole-centre position, world [m], (3,)."""
    @property
    def rotation(self) -> _F64:
        """Sole orientation, world, (3, 3)."""
    @property
    def velocity(self) -> _F64:
        """[linear; angular] velocity [m/s, rad/s], (6,)."""
    @property
    def acceleration(self) -> _F64:
        """[linear; angular] classical acceleration [m/s², rad/s²], (6,)."""
    @property
    def contact(self) -> bool:
        """True while the foot stands."""

@final
class Targets:
    """The targets of one controller tick: the pattern sample (COM and HAM with their rates),
    the base orientation, angular velocity and acceleration (world), and both soles."""

    def __new__(
        cls,
        *,
        com: ArrayLike,
        left: FootTarget,
        right: FootTarget,
        com_velocity: ArrayLike | None = None,
        com_acceleration: ArrayLike | None = None,
        ham: ArrayLike | None = None,
        ham_rate: ArrayLike | None = None,
        base_rotation: ArrayLike | None = None,
        base_angular_velocity: ArrayLike | None = None,
        base_angular_acceleration: ArrayLike | None = None,
    ) -> Targets:
        """``com``, ``com_velocity``, ``com_acceleration`` (3,) [m, m/s, m/s²]; ``ham``,
        ``ham_rate`` (2,) [kg·m²/s, N·m] about the COM; ``base_rotation`` (3, 3);
        ``base_angular_velocity``, ``base_angular_acceleration`` (3,) [rad/s, rad/s²]; unset:
        zero (identity)."""
    @property
    def com(self) -> _F64:
        """COM position [m], (3,)."""
    @property
    def com_velocity(self) -> _F64:
        """COM velocity [m/s], (3,)."""
    @property
    def com_acceleration(self) -> _F64:
        """COM acceleration [m/s²], (3,)."""
    @property
    def ham(self) -> _F64:
        """HAM about the COM (x, y) [kg·m²/s], (2,)."""
    @property
    def ham_rate(self) -> _F64:
        """Its rate [N·m], (2,)."""
    @property
    def base_rotation(self) -> _F64:
        """Base orientation, world, (3, 3)."""
    @property
    def base_angular_velocity(self) -> _F64:
        """Base angular velocity, world [rad/s], (3,)."""
    @property
    def base_angular_acceleration(self) -> _F64:
        """Base angular acceleration, world [rad/s²], (3,)."""
    @property
    def left(self) -> FootTarget:
        """The left sole."""
    @property
    def right(self) -> FootTarget:
        """The right sole."""

@final
class ControlOutput:
    """What one controller tick computed."""

    @property
    def tau(self) -> _F64:
        """Joint torques in ``Model.joint_names`` order [N·m], (n_joints,)."""
    @property
    def acceleration(self) -> _F64:
        """The accelerations v̇ the torques realise, (nv,)."""
    @property
    def wrenches(self) -> _F64:
        """Each foot's planned reaction (left, right): force, moment about the sole centre,
        world axes [N, N·m], (2, 6); zero for a swing foot."""
    @property
    def zmp(self) -> _F64:
        """The planned ZMP of the total reaction [m], (2,)."""
    @property
    def com(self) -> _F64:
        """Measured COM [m], (3,)."""
    @property
    def com_velocity(self) -> _F64:
        """Measured COM velocity [m/s], (3,)."""
    @property
    def ham(self) -> _F64:
        """Measured HAM (x, y) [kg·m²/s], (2,)."""
    @property
    def com_error(self) -> _F64:
        """COM tracking error, target − measured [m], (3,)."""
    @property
    def ham_error(self) -> _F64:
        """HAM tracking error [kg·m²/s], (2,)."""
    @property
    def base_error(self) -> _F64:
        """Base orientation error log(R_d Rᵀ) [rad], (3,)."""
    @property
    def foot_errors(self) -> _F64:
        """Each sole's pose error (left, right): position [m], rotation vector [rad], (2, 6);
        zero for a stance foot."""
    @property
    def base_residual(self) -> float:
        """Largest |base row| of the inverse dynamics with the planned wrenches [N, N·m]."""
    @property
    def zmp_commanded(self) -> _F64:
        """The ZMP the COM task commanded before its saturation in the support polygon [m],
        (2,)."""
    @property
    def zmp_saturated(self) -> bool:
        """Whether that ZMP was clamped into the support polygon."""
    @property
    def active_constraints(self) -> int:
        """Wrench-cone and effort-limit rows active at the QP's solution (0: the
        least-squares solution and its split)."""
    @property
    def effort_limits_held(self) -> bool:
        """False when the effort limits could not hold with the wrench cones (then solved
        with the cones only)."""

@final
class Controller:
    """The pattern controller of ``robot`` — task-space inverse dynamics with the stance soles
    as contact constraints, on ``Model`` only — for any loop: one call of :meth:`torques` per
    control period. It is stateful: :meth:`reset` sets the posture target and clears the
    tracking integrals (COM, HAM), which every :meth:`torques` call advances by ``dt``. One
    thread at a time (another gets :class:`gzmp.errors.ConcurrentUseError`)."""

    def __new__(
        cls, robot: Robot, settings: dict[str, Any] | None = None, *, dt: float = ...
    ) -> Controller:
        """``settings``: overrides of :func:`controller_defaults` (unknown keys refused);
        ``dt`` [s] the control period (default 1 ms)."""
    def reset(self, q: ArrayLike) -> None:
        """Clears the integrals and takes ``q`` (nq,) as the posture target."""
    def torques(self, q: ArrayLike, v: ArrayLike, targets: Targets) -> _F64:
        """The joint torques (n_joints,) [N·m] that realise ``targets`` at the measured state
        ``q`` (nq,), ``v`` (nv,) (Pinocchio's convention: base velocity in the base frame)."""
    @property
    def output(self) -> ControlOutput:
        """The last tick's output (task errors, each foot's wrench, the base residual)."""
    @property
    def settings(self) -> dict[str, Any]:
        """The settings, as :func:`controller_defaults` plus ``dt``."""
    @property
    def joint_names(self) -> list[str]:
        """The order of :meth:`torques`."""

@final
class Walker:
    """The online walk of a robot along a plan, one control period per :meth:`tick`, in any
    loop (gzmp's simulator, MuJoCo, a robot). It owns the plan (ZMP reference, sole
    trajectories), the generator and its preview queue, the legs' momentum predicted along the
    plan (settled with the pattern in Rust; for each replanned tail too), the stance references,
    the measured-ZMP feedback and the pattern controller.

    ``q`` and ``v`` are in gzmp's (Pinocchio's) convention: q = [x, y, z, qx, qy, qz, qw,
    joints], v = [base linear, base angular velocity in the base frame, joint rates]. State:
    :meth:`start` resets everything; after the plan's last step ``tick`` holds the final stance
    (:attr:`done`). One thread at a time: a second thread calling it gets
    :class:`gzmp.errors.ConcurrentUseError`; ``tick`` releases the GIL."""

    def __new__(cls, config: Any) -> Walker:
        """The walk of ``config`` (a :class:`gzmp.config.Config`): its robot, plan (the
        footsteps to ``[plan] target`` when set), generator, ``[controller]`` and ``[walk]``
        settings (``gzmp.walking.walker_parts``)."""
    @staticmethod
    def from_arrays(
        robot: Robot,
        generator: Generator,
        zmp_ref: ArrayLike,
        left: Any,
        right: Any,
        com_height: float,
        *,
        dt: float = ...,
        controller: dict[str, Any] | None = None,
        settings: dict[str, Any] | None = None,
        plan: Any = None,
    ) -> Walker:
        """A walk from sampled arrays: ``zmp_ref`` (N_g, 2) [m] at the generator's period, the
        soles ``left``/``right`` (``gzmp.footsteps.FootTrajectory``, N_g · ratio samples at the
        control period ``dt`` [s], default 1 ms), the COM height [m]; ``controller``: overrides of
        :func:`controller_defaults`; ``settings``: the walk's keys of ``defaults()["walk"]``
        (``predicted``, ``feedback``, ``cutoff``, ``single_support_only``,
        ``prediction_passes``, ``prediction_tolerance``, ``prediction_lead_in``,
        ``prediction_blend``, ``prediction_threads``, ``initial_penetration``,
        ``fall_height_ratio``, ``fall_tilt``, ``outside_support_limit``); ``plan``: the plan
        object the arrays come from (kept)."""
    def initial_configuration(self) -> _F64:
        """The standing configuration (nq,) at the plan's start: soles on the ground, COM over
        the first ZMP reference, base upright."""
    def start(self, q: ArrayLike, v: ArrayLike | None = None) -> None:
        """Starts (or restarts) the walk at the measured state (v default zero): the generator
        at rest over the first ZMP reference with the plan queued, the controller's integrals
        cleared and its posture set to ``q``, the feedback filter emptied, time 0."""
    def tick(
        self,
        q: ArrayLike,
        v: ArrayLike,
        *,
        measured_zmp: ArrayLike | None = None,
        contact: tuple[bool, bool] | None = None,
    ) -> _F64:
        """One control period (:attr:`dt`): the joint torques (n_joints,) [N·m] in
        ``Model.joint_names`` order for the measured ``q`` (nq,), ``v`` (nv,).
        ``measured_zmp`` (2,) [m, world], the ZMP measured since the last tick, is used only
        when the walk's feedback is on (None: no contact); ``contact`` (left, right) overrides
        the plan's for early or late touchdowns. Bad input (shapes, NaN, a quaternion off the
        unit sphere) raises ``InvalidArgumentError`` naming the argument and changes nothing;
        before :meth:`start` it is refused. After the plan it holds the final stance."""
    def replan(
        self, plan: Any, *, reason: str | None = None, rebase: ArrayLike | None = None
    ) -> dict[str, Any]:
        """Replaces the plan from the next generator sample on with ``plan`` (the whole new
        plan, the same past: a :class:`Plan`, e.g. ``Plan.replanned``'s; anything with
        ``zmp_reference(dt, start=)`` and ``swing_trajectories(dt, start=)``), or with a
        sampled tail ``{start, zmp_ref, left, right, ...}``. ``rebase`` (nx,): a new pattern
        state. With the predicted momentum, the tail's is predicted here. A replan into the
        past, out of the legs' reach, or malformed raises ``InvalidArgumentError`` and changes
        nothing. Returns the replan's record {time, sample, start, rebased, reason}."""
    @property
    def done(self) -> bool:
        """True once every control step of the plan has been ticked."""
    @property
    def time(self) -> float:
        """Time since :meth:`start` [s] (ticks × dt)."""
    @property
    def dt(self) -> float:
        """The control period [s]."""
    @property
    def generator_dt(self) -> float:
        """The generator's period [s]."""
    @property
    def n_steps(self) -> int:
        """Control steps of the plan in force."""
    @property
    def step_index(self) -> int:
        """The control step the next tick takes."""
    @property
    def pattern(self) -> PatternSample:
        """The generator sample in force (before the first tick: the one it will consume)."""
    @property
    def targets(self) -> Targets | None:
        """The targets of the last tick (None before the first)."""
    @property
    def output(self) -> ControlOutput:
        """The controller's output of the last tick."""
    @property
    def robot(self) -> Robot:
        """The robot walked."""
    @property
    def config(self) -> Any:
        """The configuration (None for :meth:`from_arrays`)."""
    @property
    def plan(self) -> Any:
        """The plan walked (the last replanned one)."""
    @property
    def zmp_reference(self) -> _F64:
        """The ZMP reference in force, (N_g, 2) [m]."""
    @property
    def known_momentum(self) -> dict[str, _F64] | None:
        """The known (predicted) momentum in force: ``zmp_offset``, ``ham``, ``ham_rate``
        (N_g, 2) each; None without."""
    @property
    def prediction(self) -> dict[str, Any]:
        """How the plan's prediction settled: ``passes``, ``changes`` (m, one per pass)."""
    @property
    def replans(self) -> list[dict[str, Any]]:
        """The replans taken: {time, sample, start, rebased, reason}."""
    @property
    def timing(self) -> dict[str, float]:
        """Where the walker's wall time went [s]: setup_s, prediction_s, reach_s, generator_s,
        controller_s, replan_s."""
    def copy(self) -> Walker:
        """An independent copy (its own state)."""
    def __copy__(self) -> Walker: ...

def run_walk(
    walker: Walker,
    simulator: Simulator,
    *,
    progress: Callable[[int, int], bool | None] | None = None,
    replan: Callable[[dict[str, Any]], Any] | None = None,
) -> dict[str, Any]:
    """Runs ``walker`` in ``simulator`` (the same model and period) from the plan's standing
    start to its end, a fall (``fell_at``, ``stop_reason``) or ``progress(done, total)``
    returning False (called every simulated second); use :func:`gzmp.run`. Returns
    ``channels`` (name → (N, *shape) array, :func:`walk_channels`) and the summary: ``dt``,
    ``effort_clamped``, ``limit_excess`` (n_joints,), ``max_base_residual``, ``fell_at``,
    ``stop_reason``, ``timing`` (total_s, setup_s, prediction_s, reach_s, generator_s,
    controller_s, simulator_s, replan_s), ``replans``.

    ``replan(state)`` is called at every generator sample k before the walker consumes it,
    with ``state`` = {``sample``: k, ``time`` [s], ``com`` (3,) and ``com_velocity`` (3,)
    measured, ``zmp`` (2,) measured in the last step (NaN without contact), ``pattern`` (nx,),
    ``error_sum`` (2,), ``ratio``, ``dt``}; it returns None, a replan (as
    :meth:`Walker.replan` takes: ``{"plan", "reason", "rebase"}`` or a sampled tail) or a list
    of them, best first — the walker takes the first it accepts (a single one it refuses is an
    error; several all refused keep the plan) and ``replan.accepted(index)`` is called when
    the callback has that method. An exception in a callback stops the walk and is raised."""

def walk_channels() -> list[dict[str, Any]]:
    """Every channel of a walk's log, from the Rust log: ``name``, ``shape`` per step (``nq``,
    ``nv``, ``n_joints`` or a number), ``unit``, ``doc``, ``dtype``."""

def defaults() -> dict[str, dict[str, Any]]:
    """Every default of gzmp, owned once in Rust: ``generator`` (:class:`Generator`'s),
    ``simulator`` (:class:`Simulator`'s), ``walk`` (the online walk's and its closed loop's,
    the fall criteria included) and ``controller`` (:func:`controller_defaults`)."""

def _panic_for_tests(message: str) -> None:
    """Panics inside the Rust guard; raises ``InternalError`` (for the tests)."""
