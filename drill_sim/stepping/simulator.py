"""`Simulator`: the drillstring model as a plain library object.

A worker process, the ROS node, the CLI and the tests all drive the rig through this class:
set commands, advance time, read :class:`~drill_sim.outputs.Outputs`. It imports no
ROS and holds no global state, so two simulators in one process are independent, and the same
inputs give bit-identical outputs (the kernels run single-threaded, in a fixed order).

Time integration: HHT-α (Hilber, Hughes & Taylor 1977) with modified Newton iterations on a
band Cholesky factor of the effective matrix c₀M + (1+α)(K + c₁C) + diag(tangent). The factor
is computed at the start and again only when the iteration stalls, which happens when the
contact or stick set has changed enough; each step therefore costs O(n) (a few band solves
and force evaluations), and a refactorisation O(n b²).
"""

from __future__ import annotations

import math
from time import perf_counter
from collections.abc import Callable
import copy
from dataclasses import dataclass, fields
from typing import Any, NamedTuple

import numpy as np

from drill_sim.config import BitLaw, Config, DriveMode, Integrator, changed_keys, with_overrides
from drill_sim.errors import CommandError, ConfigError, SolverError
from drill_sim.linalg import banded
from drill_sim.stepping.limits import hook_load_limits
from drill_sim.outputs import BitRegime, LateralStations, Outputs
from drill_sim.physics import bundles as pb
from drill_sim.physics import _kernels as physics_kernels
from drill_sim.physics import buckling
from drill_sim.physics.dofs import N_DOF, TX, U, V, W
from drill_sim.physics.model import build_model
from drill_sim.physics.statics import Equilibrium, start_equilibrium
from drill_sim.stepping import _kernels as kern
from drill_sim.units import rad_s_to_rpm

FAST_ITERATIONS = 8  # modified-Newton iterations before a step is retried with a fresh factor
RENEW_AT = 5  # a step's 5th iteration renews the factor from its iterate (3: 5-15 % faster, failed lab runs)
UPDATE_CAPACITY = 8  # rank-one updates of a factor for stick/slip switches before it is renewed (kern.FactorUpdates)
MAX_HALVINGS = 4  # a stalled step is retried down to dt / 2**MAX_HALVINGS
BATCH_WALL_S = 0.05  # wall time of one numba batch in advance(): how often a stop request is seen
MAX_BATCH_STEPS = 1 << 20
RUNTIME_KEYS = (  # config keys that change in the field and so may change mid-run (Simulator.retune)
    "bit.rgd.",
    "bit.velocity_weakening.",
    "contact.static_friction",
    "contact.kinetic_friction",
    "contact.stribeck_speed",
    "mud.",
    "top_drive.speed_kp",
    "top_drive.speed_ki",
    "top_drive.max_torque",
    "top_drive.max_speed",
    "top_drive.hook_load_rate",
    "output.stick_speed",
)


@dataclass
class _Level:
    """Integrator coefficients, effective matrix and its current factor for one step size."""

    scheme: kern.Scheme
    base_matrix: np.ndarray  # c₀M + (1+α)(K + c₁C), decoupled lower band (without the tangent diagonal)
    stiffness_damping: tuple[np.ndarray, np.ndarray]  # K + c₁C as node blocks
    rows: np.ndarray | None = None  # the current factor (row layout), None until first factorised
    diagonal: np.ndarray | None = None  # the tangent diagonal inside it
    point_tangent: np.ndarray | None = None  # the contact points' tangent blocks inside it
    roll_coupling: np.ndarray | None = None  # the nodes' (w, θx) tangent entries inside it
    updates: kern.FactorUpdates | None = None  # its rank-one updates for contacts that switched stick/slip since


@dataclass
class SimState:
    """Everything that evolves. ``copy()`` gives an independent snapshot (for reset and tests).

    The array fields are those of :class:`drill_sim.physics.bundles.StepState` (the kernels'
    view is :attr:`kernel_state`); the rest is bookkeeping.
    """

    time: float
    q: np.ndarray  # displacements, node-major [m, rad]
    v: np.ndarray  # velocities [m/s, rad/s]
    a: np.ndarray  # accelerations [m/s², rad/s²]
    g: np.ndarray  # net non-inertial force at the committed state (HHT needs it) [N, N·m]
    wall_force: np.ndarray  # (n_contacts, 2) committed elastic friction force (circumferential, axial) [N]
    wall_stuck: np.ndarray  # (n_contacts,) int8
    normal: np.ndarray  # (n_contacts,) wall normal force [N], nodes first
    axial_force: np.ndarray  # effective tension per element [N]
    bit: np.ndarray  # B_* vector (physics.bundles)
    drive: np.ndarray  # D_* vector
    surface: pb.RockSurface  # the rock surface the blades left
    commands: np.ndarray  # C_* vector in force (hook load after the rate limit, and its setpoint)
    steps: int = 0
    refactorisations: int = 0
    newton_iterations: int = 0  # modified-Newton iterations (force passes) of the converged attempts
    substeps: int = 0  # half steps taken where a full step stalled

    @property
    def kernel_state(self) -> pb.StepState:
        return pb.StepState(self.q, self.v, self.a, self.g, self.wall_force, self.wall_stuck, self.normal,
                            self.axial_force, self.bit, self.drive)

    @property
    def hook_load_cmd(self) -> float:
        return float(self.commands[pb.C_HOOK_TARGET])

    def copy(self) -> SimState:
        snapshot = copy.copy(self)
        for f in fields(self):
            value = getattr(self, f.name)
            if isinstance(value, np.ndarray):
                setattr(snapshot, f.name, value.copy())
        snapshot.surface = pb.RockSurface(*(np.copy(a) for a in self.surface))
        return snapshot


def rgd_depth_for_weight(config: Config, weight: float) -> float:
    """Depth of cut per revolution d [m] at which the RGD law carries ``weight`` [N] (inverse of W(d))."""
    rgd, a = config.bit.rgd, config.bit.radius
    if weight <= 0.0:
        return 0.0
    cut = rgd.cutting_orientation * rgd.intrinsic_specific_energy * a
    flat = a * rgd.wear_flat_length * rgd.contact_strength
    d = (weight - flat) / cut
    if d >= rgd.contact_ramp_depth:
        return d
    return weight / (cut + flat / rgd.contact_ramp_depth)


class Commands(NamedTuple):
    mode: DriveMode
    speed: float  # ω_cmd [rad/s] (used in speed mode)
    torque: float  # motor torque command [N·m] (used in torque mode)
    hook_load_cmd: float  # hook load setpoint [N] (the autodriller's, while it is on)
    hook_load: float  # hook load applied, after the rate limit [N]
    wob_cmd: float | None  # autodriller WOB set-point [N]; None while the hook load is commanded


class Simulator:
    """The simulated rig. Construct from a :class:`Config`; starts at static equilibrium."""

    def __init__(self, config: Config) -> None:
        self.config = config
        solver = config.solver
        self.dt = solver.time_step
        self.alpha = solver.hht_alpha if solver.integrator is Integrator.HHT else 0.0
        self.beta = (1.0 - self.alpha) ** 2 / 4.0
        self.gamma = 0.5 - self.alpha
        self._setup_model(config)
        self.hook_limits.check(config.top_drive.initial_hook_load, "top_drive.initial_hook_load", ConfigError)
        self.equilibrium = self._equilibrium()
        self._initial = self._initial_state(self.equilibrium)
        self.force_scale = max(float(np.abs(self.model.constant_force).max()), self.equilibrium.wob,
                               float(self.model.node_buoyed_weight.max()), 1e-6)
        self.state = self._initial.copy()
        self._factorise(self._level(0), self.state.kernel_state, self.state.commands)
        self._initial_factor = self._factor_copy(self._levels[0])
        self._initial_stale = False

    def _parameters(self, config: Config) -> pb.Parameters:
        """The kernels' parameters, with the autodriller held within the hook-load limits a command has."""
        params = pb.parameters(config, self.model)
        return params._replace(drive=params.drive._replace(max_hook_load=self.hook_limits.maximum))

    def _setup_model(self, config: Config) -> None:
        """Everything derived from the config's model part: mesh, matrices, kernel bundles."""
        m = self.model = build_model(config)
        self.hook_limits = hook_load_limits(config, m)  # buoyancy changes with the mud
        self.params = self._parameters(config)
        self.string = pb.string_arrays(m)
        self.matrices = kern.LinearMatrices(banded.to_blocks(m.mass), banded.to_blocks(m.stiffness),
                                            banded.to_blocks(m.damping))
        self._position = banded.decoupled_order(m.n_nodes)
        self._fixed_decoupled = np.isin(np.arange(m.n_dof), self._position[m.fixed])
        n = m.n_dof
        self._work = kern.Work(np.zeros(n), np.zeros(n), np.zeros(n), np.zeros(n), np.zeros(n))
        self._batch_steps = 64  # grows to BATCH_WALL_S of steps after the first batch
        self._counters = np.zeros(3, dtype=np.int64)  # refactorisations, 1 if a renewed factor was not SPD, iterations
        self._levels: list[_Level] = []
        self._trial = pb.new_step_state(m)
        self._bit_u = m.bit_node * N_DOF + U
        self._bit_theta = m.bit_node * N_DOF + TX

    # ------------------------------------------------------------------ set-up

    def _equilibrium(self) -> Equilibrium:
        return start_equilibrium(self.model, self.params)

    def _initial_state(self, eq: Equilibrium) -> SimState:
        model, config = self.model, self.config
        zeros = pb.new_step_state(model)
        bit = zeros.bit
        bit[pb.B_STUCK] = 1.0
        bit[pb.B_REGIME] = BitRegime.STICK if eq.wob > 0 else BitRegime.OFF_BOTTOM
        bit[pb.B_WOB] = eq.wob
        u_bit = eq.q[self._bit_u]
        standoff = config.bit.initial_standoff
        surface = pb.new_rock_surface()
        if config.bit.law is BitLaw.RGD:
            depth = rgd_depth_for_weight(config, eq.wob) if standoff == 0.0 else 0.0
            bit[pb.B_PRE_SLOPE] = depth / (2.0 * math.pi)
            bit[pb.B_DOC] = depth
            surface.position[0] = (u_bit + standoff - depth / config.bit.blades
                                   + bit[pb.B_PRE_SLOPE] * 2 * math.pi / config.bit.blades)
        else:
            bit[pb.B_ROCK] = u_bit + standoff - eq.wob / config.bit.velocity_weakening.rock_stiffness
            bit[pb.B_DOC] = config.bit.velocity_weakening.drillability * eq.wob
        commands = pb.new_commands()
        commands[pb.C_SPEED] = config.top_drive.initial_speed_cmd
        commands[pb.C_HOOK] = commands[pb.C_HOOK_TARGET] = eq.hook_load
        commands[pb.C_MODE] = pb.MODE_SPEED if config.top_drive.mode is DriveMode.SPEED else pb.MODE_TORQUE
        if config.top_drive.initial_wob is not None:
            commands[pb.C_WOB_TARGET] = config.top_drive.initial_wob
        state = SimState(
            time=0.0, q=eq.q.copy(), v=zeros.v, a=zeros.a, g=zeros.g, wall_force=zeros.wall_force,
            wall_stuck=np.ones(model.n_contacts, dtype=np.int8), normal=eq.normal_force.copy(),
            axial_force=eq.axial_force.copy(), bit=bit, drive=zeros.drive, surface=surface, commands=commands,
        )
        # g at rest, with the equilibrium's contact and bit state: the HHT history term
        trial = self._net_force(state)
        state.g[:] = trial.g
        for index in (pb.B_TORQUE, pb.B_REGIME, pb.B_WOB, pb.B_TOB, pb.B_DOC):  # what the bit law computes;
            state.bit[index] = trial.bit[index]  # the rock state (pre-history slope, rock face) is the set-up's
        state.bit[pb.B_STUCK] = 1.0
        state.normal[:] = trial.normal
        state.a[:] = self._rest_acceleration(state)
        return state

    def _rest_acceleration(self, state: SimState) -> np.ndarray:
        """a = -M⁻¹ g: the acceleration that the forces of ``state`` give (≈ 0 at equilibrium)."""
        fixed = self.model.fixed
        mass = banded.pinned(self.model.mass, fixed)
        a = banded.reference_solve(mass, -np.where(fixed, 0.0, state.g))
        return np.where(fixed, 0.0, a)

    def _level(self, depth: int) -> _Level:
        """Integrator coefficients and factor for a step of dt / 2**depth (made on first use)."""
        m = self.model
        while len(self._levels) <= depth:
            dt = self.dt / 2 ** len(self._levels)
            c0, c1 = 1.0 / (self.beta * dt**2), self.gamma / (self.beta * dt)
            scheme = kern.Scheme(dt=dt, alpha=self.alpha, beta=self.beta, gamma=self.gamma, c0=c0, c1=c1,
                                 tolerance=self.config.solver.tolerance, force_scale=self.force_scale,
                                 renew_at=RENEW_AT)
            base = banded.to_decoupled(c0 * m.mass + (1.0 + self.alpha) * (m.stiffness + c1 * m.damping),
                                       self._position)
            self._levels.append(_Level(scheme, base, banded.to_blocks(m.stiffness + c1 * m.damping)))
        return self._levels[depth]

    def _factor(self, level: _Level) -> kern.Factor:
        assert level.rows is not None and level.diagonal is not None and level.roll_coupling is not None \
            and level.point_tangent is not None and level.updates is not None, "factorised on first use"
        return kern.Factor(level.rows, level.diagonal, level.roll_coupling, level.point_tangent, level.base_matrix,
                           level.stiffness_damping, self._position, self._fixed_decoupled, level.updates)

    @staticmethod
    def _factor_copy(level: _Level) -> tuple[Any, ...]:
        assert level.rows is not None and level.diagonal is not None and level.roll_coupling is not None \
            and level.point_tangent is not None and level.updates is not None, "factorised on first use"
        return (level.rows.copy(), level.diagonal.copy(), level.roll_coupling.copy(), level.point_tangent.copy(),
                kern.FactorUpdates(*(field.copy() for field in level.updates)))

    def _factorise(self, level: _Level, state: pb.StepState, commands: np.ndarray) -> None:
        """Factor the effective matrix of ``level`` with the tangent of ``state``."""
        n = self.model.n_dof
        level.rows = np.empty((n, level.base_matrix.shape[0]))
        level.diagonal = np.zeros(n)
        level.roll_coupling = np.zeros(self.model.n_nodes)
        level.point_tangent = np.zeros((self.string.point_element.size, physics_kernels.N_POINT_TANGENT))
        nodes = self.model.n_nodes
        level.updates = kern.FactorUpdates(
            vectors=np.zeros((UPDATE_CAPACITY, n)), node=np.zeros(UPDATE_CAPACITY, dtype=np.int64),
            shape=np.zeros((UPDATE_CAPACITY, 3)), delta=np.zeros(UPDATE_CAPACITY), gain=np.zeros(UPDATE_CAPACITY),
            used=np.zeros(1, dtype=np.int64), stiffness=np.zeros(nodes), stuck=np.zeros(nodes, dtype=np.int8))
        if not kern.renew_factor(level.scheme, self._factor(level), self.string, self.params, commands, state):
            level.rows = None  # the next step factorises again
            raise self._failure(0, math.nan, state.axial_force)

    def _failure(self, iterations: int, residual: float, axial_force: np.ndarray) -> SolverError:
        """The error of a failed step, naming buckling as its cause when the last good state shows it."""
        at = self.state.time if hasattr(self, "state") else 0.0
        loads = buckling.check(self.model, axial_force)
        return SolverError(at, iterations, residual, loads.describe() if loads.buckled else None)

    def _net_force(self, state: SimState) -> pb.StepState:
        """The net force and force-side state at ``state``'s own q, v (into the trial arrays)."""
        physics_kernels.net_force(state.q, state.v, self.dt, self.matrices, self.string, self.params,
                                  state.commands, state.kernel_state, state.surface, self._trial)
        return self._trial

    # ------------------------------------------------------------------ commands

    def set_speed_command(self, omega: float) -> None:
        """Top-drive speed setpoint ω_cmd [rad/s] for the drive's speed loop (switches to speed mode)."""
        value = _checked("top_drive/speed_cmd", omega, 0.0, self.config.top_drive.max_speed)
        self.state.commands[pb.C_SPEED] = value
        self.state.commands[pb.C_MODE] = pb.MODE_SPEED

    def set_torque_command(self, torque: float) -> None:
        """Motor torque [N·m] applied directly (switches to torque mode)."""
        limit = self.config.top_drive.max_torque
        value = _checked("top_drive/torque_cmd", torque, -limit, limit)
        self.state.commands[pb.C_TORQUE] = value
        self.state.commands[pb.C_MODE] = pb.MODE_TORQUE

    def set_hook_load_command(self, hook_load: float) -> None:
        """Hook load setpoint [N]; the applied hook load follows it at ``top_drive.hook_load_rate``.

        Switches the autodriller off (the hook load is commanded).
        """
        self.state.commands[pb.C_HOOK_TARGET] = self.hook_limits.check(hook_load)
        self.state.commands[pb.C_WOB_TARGET] = math.nan

    def set_wob_command(self, wob: float) -> None:
        """WOB set-point [N] for the autodriller, which moves the hook load to hold it.

        dHL/dt = K_ad (WOB - WOB_cmd) (``top_drive.autodriller_gain``), within the hoist's rate
        ``top_drive.hook_load_rate`` and HL ≥ 0; a hook-load command switches it off again.
        """
        self.state.commands[pb.C_WOB_TARGET] = _checked("wob_cmd", wob, 0.0, math.inf)

    @property
    def time(self) -> float:
        return self.state.time

    def commands(self) -> Commands:
        """The commands in force (what the next step will use)."""
        c = self.state.commands
        mode = DriveMode.TORQUE if c[pb.C_MODE] == pb.MODE_TORQUE else DriveMode.SPEED
        return Commands(mode, float(c[pb.C_SPEED]), float(c[pb.C_TORQUE]), float(c[pb.C_HOOK_TARGET]),
                        float(c[pb.C_HOOK]), None if math.isnan(c[pb.C_WOB_TARGET]) else float(c[pb.C_WOB_TARGET]))

    def impose(self, q: np.ndarray | None = None, v: np.ndarray | None = None) -> None:
        """Replace displacements and/or velocities (node-major DOF vectors) and restart from them.

        For tests and restarts: the HHT history force and the acceleration are recomputed so the
        next step starts consistently; fixed DOFs stay at zero.
        """
        s = self.state
        if q is not None:
            s.q[:] = np.where(self.model.fixed, 0.0, q)
        if v is not None:
            s.v[:] = np.where(self.model.fixed, 0.0, v)
        s.g[:] = self._net_force(s).g
        s.a[:] = self._rest_acceleration(s)
        self._factorise(self._level(0), s.kernel_state, s.commands)

    def retune(self, overrides: list[str] | tuple[str, ...] | dict[str, Any]) -> Config:
        """Change parameters that change in the field, mid-run; returns the new config.

        Allowed: the formation (``bit.rgd.*``, ``bit.velocity_weakening.*``), wall friction,
        the mud (``mud.*``), the drive's tuning and limits, and ``output.stick_speed``. Anything
        else (mesh, pipe, well, solver) is refused with :class:`ConfigError` and nothing changes;
        so is an invalid value. The state carries on; a mud change rebuilds the matrices (the
        mesh stays) and takes effect as a load change, as it would on the rig.
        """
        new = with_overrides(self.config, overrides)
        changed = changed_keys(self.config, new)
        frozen = [key for key in changed if not key.startswith(RUNTIME_KEYS)]
        if frozen:
            raise ConfigError(f"{frozen[0]}: cannot change during a run; set it at start (--set)")
        if not changed:
            return self.config
        self.config = new
        if any(key.startswith("mud.") for key in changed):
            self._setup_model(new)
            self._initial_stale = True
        else:
            self.params = self._parameters(new)
            del self._levels[1:]
        s = self.state
        s.g[:] = self._net_force(s).g  # the HHT history term under the new parameters
        self._factorise(self._level(0), s.kernel_state, s.commands)
        return new

    def reset(self) -> None:
        """Back to the initial static equilibrium and initial commands (of the current config)."""
        if self._initial_stale:
            self.equilibrium = self._equilibrium()
            self._initial = self._initial_state(self.equilibrium)
            self._factorise(self._level(0), self._initial.kernel_state, self._initial.commands)
            self._initial_factor = self._factor_copy(self._levels[0])
            self._initial_stale = False
        self.state = self._initial.copy()
        del self._levels[1:]
        level = self._levels[0]
        rows, diagonal, roll_coupling, point_tangent, updates = self._initial_factor
        level.rows, level.diagonal, level.roll_coupling, level.point_tangent = (
            rows.copy(), diagonal.copy(), roll_coupling.copy(), point_tangent.copy())
        level.updates = kern.FactorUpdates(*(field.copy() for field in updates))

    # ------------------------------------------------------------------ stepping

    def step(self) -> None:
        """Advance one time step ``solver.time_step``. On failure the state stays at the last good step.

        A step whose Newton iteration stalls even after refactorising is retried as two half
        steps, down to dt/2**MAX_HALVINGS, before a :class:`SolverError` is raised: the rare
        violent event (a bit bounce, the whole string breaking free) then costs a few small
        steps instead of ending the run.
        """
        self._substep(0)
        s = self.state
        s.steps += 1
        s.time = s.steps * self.dt

    def _substep(self, depth: int) -> None:
        s = self.state
        level = self._level(depth)
        if level.rows is None:
            self._factorise(level, s.kernel_state, s.commands)
        hook = kern.apply_hook_rate_limit(level.scheme, self.params, s.commands, s.kernel_state)
        first_try = self._first_try_iterations()
        iterations, residual = self._attempt(level, first_try)
        if iterations > first_try:
            self._factorise(level, self._trial, s.commands)
            s.refactorisations += 1
            # plain modified Newton on that factor: renewing from iterates that already failed
            # can lock a non-smooth step into a cycle (a lab run stalled at 6e-5 after halvings)
            iterations, residual = self._attempt(level, self.config.solver.max_iterations, renew=False)
        if iterations <= self.config.solver.max_iterations:
            kern.commit_step(self.string, self.params, s.kernel_state, s.surface, self._trial)
            s.newton_iterations += iterations
            return
        s.commands[pb.C_HOOK] = hook
        if depth == MAX_HALVINGS:
            raise self._failure(iterations - 1, residual, s.axial_force)
        if depth > 0:
            self._substep(depth + 1)
            self._substep(depth + 1)
            return
        snapshot = s.copy()  # half steps commit; a failure deeper down must not leave half a step
        try:
            self._substep(1)
            self._substep(1)
        except SolverError:
            self.state = snapshot
            raise
        self.state.substeps += 2

    def _first_try_iterations(self) -> int:
        """Iterations a step gets before it is retried with a fresh factor: never more than
        ``solver.max_iterations`` allows in all."""
        return min(FAST_ITERATIONS, self.config.solver.max_iterations)

    def _attempt(self, level: _Level, max_iter: int, renew: bool = True) -> tuple[int, float]:
        """One try at the step on ``level``'s factor; ``renew``: the factor may be renewed inside it
        (Scheme.renew_at). A renewed matrix that is not positive definite ends the try unconverged."""
        s = self.state
        scheme = level.scheme if renew else level.scheme._replace(renew_at=0, switch_updates=False)
        iterations, residual, renewed = kern.hht_step(scheme, max_iter, self._factor(level), self.matrices,
                                                      self.string, self.params, s.commands, s.kernel_state, s.surface,
                                                      self._trial, self._work)
        if renewed < 0:
            self._factorise(level, s.kernel_state, s.commands)  # back to a usable factor
            return max_iter + 1, math.inf
        s.refactorisations += renewed
        return iterations, residual

    def advance(self, duration: float, stop: Callable[[], bool] | None = None) -> bool:
        """Step until ``duration`` more simulated seconds have passed (whole steps).

        Runs of ordinary steps go through numba in batches of about ``BATCH_WALL_S`` of wall time
        each; a step that stalls takes the slow path of :meth:`step`. The result is identical to
        calling :meth:`step` repeatedly. ``stop`` is asked between batches: when it returns True
        the call returns early (at a whole step) with False, so a signal is answered promptly
        whatever the time step or mesh. Returns True when the whole duration was simulated.
        """
        s = self.state
        target = s.steps + int(round(duration / self.dt))
        while s.steps < target:
            if stop is not None and stop():
                return False
            count = min(target - s.steps, self._batch_steps)
            started = perf_counter()
            done = self._fast_steps(count)
            s.steps += done
            s.time = s.steps * self.dt
            if done == count:
                self._adapt_batch(count, perf_counter() - started)
            elif s.steps < target:
                self.step()
        return True

    def _adapt_batch(self, steps: int, wall: float) -> None:
        """Size the next batches to take about BATCH_WALL_S of wall time."""
        per_step = wall / steps
        if per_step > 0.0:
            self._batch_steps = max(1, min(MAX_BATCH_STEPS, int(BATCH_WALL_S / per_step)))

    def _fast_steps(self, count: int) -> int:
        s, level = self.state, self._level(0)
        if level.rows is None:
            self._factorise(level, s.kernel_state, s.commands)
        self._counters[:] = 0
        done = kern.advance_steps(count, self._first_try_iterations(), level.scheme, self._factor(level), self.matrices,
                                  self.string, self.params, s.commands, s.kernel_state, s.surface, self._trial,
                                  self._work, self._counters)
        s.refactorisations += int(self._counters[0])
        s.newton_iterations += int(self._counters[2])
        if self._counters[1]:  # a factor renewed from an iterate was not SPD: the slow path takes that step
            self._factorise(level, s.kernel_state, s.commands)
        return done

    # ------------------------------------------------------------------ outputs

    def outputs(self) -> Outputs:
        s, m, cfg = self.state, self.model, self.config
        bit_speed = float(s.v[self._bit_theta])
        top = m.sections[int(m.element_section[0])]  # the top element's own section (mesh order)
        surface_torque = top.torsional_stiffness * (s.q[TX] - s.q[N_DOF + TX]) / m.element_length[0]
        nodes = m.station_nodes
        y = s.q[nodes * N_DOF + V]
        z = s.q[nodes * N_DOF + W]
        lateral = LateralStations(
            axial_position=m.node_x[nodes].copy(), y=y.copy(), z=z.copy(), radial=np.hypot(y, z),
            contact_force=s.normal[nodes].copy(),
        )
        u_bit = float(s.q[self._bit_u])
        return Outputs(
            time=s.time,
            bit_speed=bit_speed,
            bit_rpm=rad_s_to_rpm(bit_speed),
            wob=float(s.bit[pb.B_WOB]),
            tob=float(s.bit[pb.B_TOB]),
            surface_torque=float(surface_torque),
            top_drive_speed=float(s.v[TX]),
            top_drive_speed_cmd=float(s.commands[pb.C_SPEED]),
            motor_torque=float(s.drive[pb.D_MOTOR]),
            hook_load=float(s.commands[pb.C_HOOK]),
            depth_of_cut=float(s.bit[pb.B_DOC]),
            rop=float(s.v[self._bit_u]),
            bit_depth=cfg.well.vertical_length + m.length + u_bit - float(self._initial.q[self._bit_u]),
            regime=BitRegime(int(s.bit[pb.B_REGIME])),
            stuck=abs(bit_speed) < cfg.output.stick_speed,
            lateral=lateral,
        )


def _checked(name: str, value: float, low: float, high: float) -> float:
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise CommandError(f"{name}: {value!r} is not a number") from None
    if not math.isfinite(number):
        raise CommandError(f"{name}: {number} is not finite")
    if number < low or number > high:
        raise CommandError(f"{name}: {number:g} is outside [{low:g}, {high:g}]")
    return number
