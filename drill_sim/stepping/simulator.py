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
from dataclasses import dataclass, replace
from typing import NamedTuple

import numpy as np

from drill_sim.config import BitLaw, Config, DriveMode, Integrator, changed_keys, with_overrides
from drill_sim.errors import CommandError, ConfigError, SolverError
from drill_sim.physics import _kernels as kern
from drill_sim.physics.model import DOF, N_DOF, DrillstringModel, build_model
from drill_sim.physics.statics import Equilibrium, _pin, solve_static
from drill_sim.linalg import banded
from drill_sim.stepping.limits import hook_load_limits
from drill_sim.outputs import BitRegime, LateralStations, Outputs

HISTORY_SIZE = 4096  # samples of the rock surface; covers > 2π/n_b of bit angle (see surface_push)
FAST_ITERATIONS = 8  # modified-Newton iterations before a step is retried with a fresh factor
REFACTOR_AFTER = 5  # a step needing more iterations renews the factor for the next (cheap at bandwidth 3)
MAX_HALVINGS = 4  # a stalled step is retried down to dt / 2**MAX_HALVINGS
RUNTIME_KEYS = (  # config keys that change in the field and so may change mid-run (Simulator.retune)
    "bit.rgd.",
    "bit.velocity_weakening.",
    "contact.static_friction",
    "contact.kinetic_friction",
    "mud.",
    "top_drive.speed_kp",
    "top_drive.speed_ki",
    "top_drive.max_torque",
    "top_drive.max_speed",
    "top_drive.hook_load_rate",
    "output.stick_speed",
)


@dataclass
class _Stepping:
    """HHT coefficients, effective matrix and its current factor for one step size."""

    dt: float
    c0: float  # 1/(β dt²)
    c1: float  # γ/(β dt)
    base_matrix: np.ndarray  # c₀M + (1+α)(K + c₁C), decoupled lower band (without the tangent diagonal)
    stiffness_damping: tuple[np.ndarray, np.ndarray]  # K + c₁C as node blocks
    factor: np.ndarray | None = None
    factor_diagonal: np.ndarray | None = None

    @classmethod
    def build(cls, sim: Simulator, dt: float) -> _Stepping:
        m = sim.model
        c0, c1 = 1.0 / (sim.beta * dt**2), sim.gamma / (sim.beta * dt)
        base = sim._decoupled(c0 * m.mass + (1.0 + sim.alpha) * (m.stiffness + c1 * m.damping))
        return cls(dt, c0, c1, base, banded.to_blocks(m.stiffness + c1 * m.damping))


@dataclass
class SimState:
    """Everything that evolves. ``copy()`` gives an independent snapshot (for reset and tests)."""

    time: float
    q: np.ndarray
    v: np.ndarray
    a: np.ndarray
    g: np.ndarray  # net non-inertial force at the committed state (HHT needs it)
    wall_force: np.ndarray  # (n_nodes, 2) committed friction force (circumferential, axial)
    wall_stuck: np.ndarray  # (n_nodes,) int8
    normal: np.ndarray  # (n_nodes,) wall normal force
    bit: np.ndarray  # B_* vector
    drive: np.ndarray  # D_* vector
    hist_phi: np.ndarray
    hist_u: np.ndarray
    hist_meta: np.ndarray
    axial_force: np.ndarray  # effective tension per element
    commands: np.ndarray  # C_* vector in force (hook load after the rate limit)
    hook_load_cmd: float
    steps: int = 0
    refactorisations: int = 0
    substeps: int = 0  # half steps taken where a full step stalled

    def copy(self) -> SimState:
        return replace(self, **{k: np.copy(v) for k, v in self.__dict__.items() if isinstance(v, np.ndarray)})


@dataclass
class _Trial:
    """Scratch arrays of one step attempt."""

    q: np.ndarray
    v: np.ndarray
    a: np.ndarray
    g: np.ndarray
    wall_force: np.ndarray
    wall_stuck: np.ndarray
    normal: np.ndarray
    bit: np.ndarray
    drive: np.ndarray
    axial_force: np.ndarray
    residual: np.ndarray
    linear: np.ndarray
    total: np.ndarray
    nonlinear: np.ndarray


def pack_parameters(config: Config, model: DrillstringModel) -> np.ndarray:
    """The float64 parameter vector the kernels read (indices ``kern.P_*``)."""
    p = np.zeros(kern.P_COUNT)
    c, bit, rgd, vw, td = config.contact, config.bit, config.bit.rgd, config.bit.velocity_weakening, config.top_drive
    p[kern.P_MU_S], p[kern.P_MU_K] = c.static_friction, c.kinetic_friction
    p[kern.P_KP], p[kern.P_KI], p[kern.P_TMAX] = td.speed_kp, td.speed_ki, td.max_torque
    p[kern.P_BLADES], p[kern.P_RADIUS] = bit.blades, bit.radius
    p[kern.P_EPS], p[kern.P_ZETA], p[kern.P_SIGMA] = rgd.intrinsic_specific_energy, rgd.cutting_orientation, rgd.contact_strength
    p[kern.P_ELL], p[kern.P_MUB], p[kern.P_GAMMA] = rgd.wear_flat_length, rgd.friction, rgd.geometry_number
    p[kern.P_DF], p[kern.P_KB] = rgd.contact_ramp_depth, bit.stick_stiffness
    p[kern.P_VW_MUS], p[kern.P_VW_MUK], p[kern.P_VW_OMS] = vw.static_friction, vw.kinetic_friction, vw.stribeck_speed
    p[kern.P_VW_KR], p[kern.P_VW_KD] = vw.rock_stiffness, vw.drillability
    if bit.law is BitLaw.VELOCITY_WEAKENING:
        p[kern.P_BIT_LAW] = kern.BIT_VW
        p[kern.P_GAMMA] = rgd.geometry_number
    p[kern.P_WV] = model.vertical_weight
    bit_inertia = model.mass[0, model.dof(model.bit_node, "theta_x")]
    p[kern.P_CB] = 2.0 * math.sqrt(bit.stick_stiffness * bit_inertia)  # critical damping of the stuck bit
    return p


def rgd_depth_for_weight(config: Config, weight: float) -> float:
    """Depth of cut per revolution d at which the RGD law carries ``weight`` (inverse of W(d))."""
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
    hook_load_cmd: float  # hook load setpoint [N]
    hook_load: float  # hook load applied, after the rate limit [N]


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
        self._factorise(self._stepping(0), self.state)
        self._initial_factor = (self._levels[0].factor.copy(), self._levels[0].factor_diagonal.copy())
        self._initial_stale = False

    def _setup_model(self, config: Config) -> None:
        """Everything derived from the config's model part: mesh, matrices, kernel parameters."""
        m = self.model = build_model(config)
        self.hook_limits = hook_load_limits(config, m)  # buoyancy changes with the mud
        self.params = pack_parameters(config, m)
        self._position = banded.decoupled_order(m.n_nodes)
        self._fixed_decoupled = np.isin(np.arange(m.n_dof), self._position[m.fixed])
        self._mass = banded.to_blocks(m.mass)
        self._stiffness = banded.to_blocks(m.stiffness)
        self._damping = banded.to_blocks(m.damping)
        self._work = (np.zeros(m.n_dof), np.zeros(m.n_dof))
        self._counters = np.zeros(1, dtype=np.int64)
        self._levels: list[_Stepping] = []
        self._trial = self._new_trial()
        bit = m.bit_node * N_DOF
        self._bit_u, self._bit_theta = bit + DOF["u"], bit + DOF["theta_x"]
        self._surface_step = 2.0 * math.pi / config.bit.blades / 512.0

    def _decoupled(self, ab: np.ndarray) -> np.ndarray:
        return banded.to_decoupled(ab, self._position)

    # ------------------------------------------------------------------ set-up

    def _equilibrium(self) -> Equilibrium:
        on_bottom = self.config.bit.initial_standoff == 0.0
        return solve_static(self.model, self.params, self.config.top_drive.initial_hook_load, on_bottom)

    def _initial_state(self, eq: Equilibrium) -> SimState:
        model, config = self.model, self.config
        n, nn = model.n_dof, model.n_nodes
        bit = np.zeros(kern.B_COUNT)
        bit[kern.B_STUCK] = 1.0
        bit[kern.B_REGIME] = BitRegime.STICK if eq.wob > 0 else BitRegime.OFF_BOTTOM
        bit[kern.B_WOB] = eq.wob
        u_bit = eq.q[model.dof(model.bit_node, "u")]
        standoff = config.bit.initial_standoff
        hist_phi = np.zeros(HISTORY_SIZE)
        hist_u = np.zeros(HISTORY_SIZE)
        if config.bit.law is BitLaw.RGD:
            depth = rgd_depth_for_weight(config, eq.wob) if standoff == 0.0 else 0.0
            bit[kern.B_PRE_SLOPE] = depth / (2.0 * math.pi)
            bit[kern.B_DOC] = depth
            hist_u[0] = u_bit + standoff - depth / config.bit.blades + bit[kern.B_PRE_SLOPE] * 2 * math.pi / config.bit.blades
        else:
            bit[kern.B_ROCK] = u_bit + standoff - eq.wob / config.bit.velocity_weakening.rock_stiffness
            bit[kern.B_DOC] = config.bit.velocity_weakening.drillability * eq.wob
        commands = np.zeros(kern.C_COUNT)
        commands[kern.C_SPEED] = config.top_drive.initial_speed_cmd
        commands[kern.C_HOOK] = eq.hook_load
        commands[kern.C_MODE] = 0.0 if config.top_drive.mode is DriveMode.SPEED else 1.0
        state = SimState(
            time=0.0, q=eq.q.copy(), v=np.zeros(n), a=np.zeros(n), g=np.zeros(n), wall_force=np.zeros((nn, 2)),
            wall_stuck=np.ones(nn, dtype=np.int8), normal=eq.normal_force.copy(), bit=bit, drive=np.zeros(kern.D_COUNT),
            hist_phi=hist_phi, hist_u=hist_u, hist_meta=np.array([0, 1], dtype=np.int64),
            axial_force=eq.axial_force.copy(), commands=commands, hook_load_cmd=eq.hook_load,
        )
        # g at rest, with the equilibrium's contact and bit state: the HHT history term
        trial = self._new_trial()
        self._net_force(state, state.q, state.v, trial)
        state.g[:] = trial.g
        state.bit[:] = trial.bit
        state.bit[kern.B_STUCK] = 1.0
        state.normal[:] = trial.normal
        state.a[:] = self._rest_acceleration(state)
        return state

    def _rest_acceleration(self, state: SimState) -> np.ndarray:
        """a = -M⁻¹ g: the acceleration that the forces of ``state`` give (≈ 0 at equilibrium)."""
        from drill_sim.linalg.banded import reference_solve

        mass = self.model.mass.copy()
        _pin(mass, self.model.fixed)
        a = reference_solve(mass, -np.where(self.model.fixed, 0.0, state.g))
        return np.where(self.model.fixed, 0.0, a)

    def _new_trial(self) -> _Trial:
        n, nn = self.model.n_dof, self.model.n_nodes
        return _Trial(np.zeros(n), np.zeros(n), np.zeros(n), np.zeros(n), np.zeros((nn, 2)),
                      np.zeros(nn, dtype=np.int8), np.zeros(nn), np.zeros(kern.B_COUNT), np.zeros(kern.D_COUNT),
                      np.zeros(self.model.element_length.size), np.zeros(n), np.zeros(n), np.zeros(n), np.zeros(n))

    def _stepping(self, depth: int) -> _Stepping:
        """Integrator coefficients and factor for a step of dt / 2**depth (made on first use)."""
        while len(self._levels) <= depth:
            self._levels.append(_Stepping.build(self, self.dt / 2 ** len(self._levels)))
        return self._levels[depth]

    def _factorise(self, level: _Stepping, state: SimState | _Trial) -> None:
        """Factor the effective matrix of ``level`` with the tangent of ``state``."""
        m = self.model
        diag = np.zeros(m.n_dof)
        kern.tangent_diagonal(state.q, level.dt, m.node_clearance, m.node_contact_radius, m.node_wall_stiffness,
                              m.node_wall_damping, m.node_stick_stiffness, m.node_stick_damping, state.wall_stuck,
                              state.normal, m.bit_node * N_DOF, self.params, self.state.commands, state.bit, level.c1,
                              self.alpha, diag)
        factor = np.empty((m.n_dof, level.base_matrix.shape[0]))
        if not kern.refactorise(level.base_matrix, self._position, self._fixed_decoupled, diag, factor):
            raise SolverError(self.state.time, 0, float("nan"))
        level.factor, level.factor_diagonal = factor, diag

    def _net_force(self, state: SimState, q: np.ndarray, v: np.ndarray, out: _Trial) -> None:
        m = self.model
        kern.net_force(q, v, state.q, self.dt, self._stiffness, self._damping, m.constant_force, m.fixed,
                       m.element_length, m.element_axial_stiffness, m.element_flow_force,
                       m.element_spin_inertia, m.node_clearance, m.node_contact_radius, m.node_wall_stiffness,
                       m.node_wall_damping, m.node_stick_stiffness, m.node_stick_damping, m.bit_node * N_DOF, self.params, state.commands,
                       state.wall_force, state.wall_stuck, state.bit, state.drive, state.hist_phi, state.hist_u,
                       state.hist_meta, out.g, out.wall_force, out.wall_stuck, out.normal, out.bit, out.drive,
                       out.axial_force)

    # ------------------------------------------------------------------ commands

    def set_speed_command(self, omega: float) -> None:
        """Top-drive speed setpoint ω_cmd [rad/s] for the drive's speed loop (switches to speed mode)."""
        value = _checked("top_drive/speed_cmd", omega, 0.0, self.config.top_drive.max_speed)
        self.state.commands[kern.C_SPEED] = value
        self.state.commands[kern.C_MODE] = 0.0

    def set_torque_command(self, torque: float) -> None:
        """Motor torque [N·m] applied directly (switches to torque mode)."""
        limit = self.config.top_drive.max_torque
        value = _checked("top_drive/torque_cmd", torque, -limit, limit)
        self.state.commands[kern.C_TORQUE] = value
        self.state.commands[kern.C_MODE] = 1.0

    def set_hook_load_command(self, hook_load: float) -> None:
        """Hook load setpoint [N]; the applied hook load follows it at ``top_drive.hook_load_rate``."""
        self.state.hook_load_cmd = self.hook_limits.check(hook_load)

    @property
    def time(self) -> float:
        return self.state.time

    def commands(self) -> Commands:
        """The commands in force (what the next step will use)."""
        c = self.state.commands
        mode = DriveMode.TORQUE if c[kern.C_MODE] else DriveMode.SPEED
        return Commands(mode, float(c[kern.C_SPEED]), float(c[kern.C_TORQUE]), self.state.hook_load_cmd,
                        float(c[kern.C_HOOK]))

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
        self._net_force(s, s.q, s.v, self._trial)
        s.g[:] = self._trial.g
        s.a[:] = self._rest_acceleration(s)
        self._factorise(self._stepping(0), s)

    def retune(self, overrides: list[str] | tuple[str, ...] | dict[str, object]) -> Config:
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
            state = self.state
            self._setup_model(new)
            self._initial_stale = True
            self.state = state
        else:
            self.params = pack_parameters(new, self.model)
            del self._levels[1:]
        s = self.state
        self._net_force(s, s.q, s.v, self._trial)  # the HHT history term under the new parameters
        s.g[:] = self._trial.g
        self._factorise(self._stepping(0), s)
        return new

    def reset(self) -> None:
        """Back to the initial static equilibrium and initial commands (of the current config)."""
        if self._initial_stale:
            self.equilibrium = self._equilibrium()
            self._initial = self._initial_state(self.equilibrium)
            self._factorise(self._stepping(0), self._initial)
            self._initial_factor = (self._levels[0].factor.copy(), self._levels[0].factor_diagonal.copy())
            self._initial_stale = False
        self.state = self._initial.copy()
        del self._levels[1:]
        self._levels[0].factor, self._levels[0].factor_diagonal = (f.copy() for f in self._initial_factor)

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
        s, t = self.state, self._trial
        level = self._stepping(depth)
        if level.factor is None:
            self._factorise(level, s)
        hook = s.commands[kern.C_HOOK]
        rate = self.config.top_drive.hook_load_rate * level.dt
        s.commands[kern.C_HOOK] = hook + min(max(s.hook_load_cmd - hook, -rate), rate)
        iterations, residual = self._attempt(level, FAST_ITERATIONS)
        if iterations > FAST_ITERATIONS:
            self._factorise(level, t)
            s.refactorisations += 1
            iterations, residual = self._attempt(level, self.config.solver.max_iterations)
        if iterations <= self.config.solver.max_iterations:
            self._commit()
            if depth == 0 and iterations > REFACTOR_AFTER:  # as advance_steps does
                self._factorise(level, s)
                s.refactorisations += 1
            return
        s.commands[kern.C_HOOK] = hook
        if depth == MAX_HALVINGS:
            raise SolverError(s.time + level.dt, iterations - 1, residual)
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

    def _attempt(self, level: _Stepping, max_iter: int) -> tuple[int, float]:
        s, t, m = self.state, self._trial, self.model
        return kern.hht_step(
            level.dt, self.alpha, self.beta, self.gamma, self.config.solver.tolerance, max_iter, self._position,
            level.factor, level.factor_diagonal, s.q, s.v, s.a, s.g, self._mass, self._stiffness, self._damping,
            level.stiffness_damping, m.constant_force, m.fixed, m.element_length,
            m.element_axial_stiffness, m.element_flow_force, m.element_spin_inertia,
            m.node_clearance, m.node_contact_radius, m.node_wall_stiffness, m.node_wall_damping, m.node_stick_stiffness,
            m.node_stick_damping, m.bit_node * N_DOF, self.params, s.commands, s.wall_force, s.wall_stuck, s.bit,
            s.drive, s.hist_phi, s.hist_u, s.hist_meta, t.q, t.v, t.a, t.g, t.wall_force, t.wall_stuck, t.normal, t.bit, t.drive,
            t.axial_force, t.residual, t.linear, t.total, t.nonlinear, *self._work, self.force_scale)

    def _commit(self) -> None:
        s, t = self.state, self._trial
        kern.commit_step(self.params, self._surface_step, self.model.bit_node * N_DOF, s.q, s.v, s.a, s.g,
                         s.wall_force, s.wall_stuck, s.normal, s.axial_force, s.bit, s.drive, s.hist_phi, s.hist_u,
                         s.hist_meta, t.q, t.v, t.a, t.g, t.wall_force, t.wall_stuck, t.normal, t.axial_force, t.bit,
                         t.drive)

    def advance(self, duration: float) -> None:
        """Step until ``duration`` more simulated seconds have passed (whole steps).

        Runs of ordinary steps go through one numba call; a step that stalls takes the slow
        path of :meth:`step`. The result is identical to calling :meth:`step` repeatedly.
        """
        s = self.state
        target = s.steps + int(round(duration / self.dt))
        while s.steps < target:
            s.steps += self._fast_steps(target - s.steps)
            s.time = s.steps * self.dt
            if s.steps < target:
                self.step()

    def _fast_steps(self, count: int) -> int:
        s, t, m = self.state, self._trial, self.model
        level = self._stepping(0)
        self._counters[0] = 0
        done = kern.advance_steps(
            count, s.hook_load_cmd, self.config.top_drive.hook_load_rate * self.dt, self._surface_step, level.dt,
            self.alpha, self.beta, self.gamma, self.config.solver.tolerance, FAST_ITERATIONS, self._position,
            level.factor, level.factor_diagonal, s.q, s.v, s.a, s.g, self._mass, self._stiffness, self._damping,
            level.stiffness_damping, m.constant_force, m.fixed, m.element_length, m.element_axial_stiffness,
            m.element_flow_force, m.element_spin_inertia, m.node_clearance, m.node_contact_radius,
            m.node_wall_stiffness, m.node_wall_damping, m.node_stick_stiffness, m.node_stick_damping,
            m.bit_node * N_DOF, self.params, s.commands, s.wall_force, s.wall_stuck, s.normal, s.axial_force, s.bit,
            s.drive, s.hist_phi, s.hist_u, s.hist_meta, t.q, t.v, t.a, t.g, t.wall_force, t.wall_stuck, t.normal,
            t.bit, t.drive, t.axial_force, t.residual, t.linear, t.total, t.nonlinear, *self._work, self.force_scale,
            level.base_matrix, self._fixed_decoupled, REFACTOR_AFTER, self._counters)
        s.refactorisations += int(self._counters[0])
        return done

    # ------------------------------------------------------------------ outputs

    def outputs(self) -> Outputs:
        s, m, cfg = self.state, self.model, self.config
        bit_speed = float(s.v[self._bit_theta])
        top = m.sections[int(m.element_section[0])]
        surface_torque = top.torsional_stiffness * (s.q[DOF["theta_x"]] - s.q[N_DOF + DOF["theta_x"]]) / m.element_length[0]
        nodes = m.station_nodes
        y = s.q[nodes * N_DOF + DOF["v"]]
        z = s.q[nodes * N_DOF + DOF["w"]]
        lateral = LateralStations(
            axial_position=m.node_x[nodes].copy(), y=y.copy(), z=z.copy(), radial=np.hypot(y, z),
            contact_force=s.normal[nodes].copy(),
        )
        u_bit = float(s.q[self._bit_u])
        return Outputs(
            time=s.time,
            bit_speed=bit_speed,
            bit_rpm=bit_speed * 60.0 / (2.0 * math.pi),
            wob=float(s.bit[kern.B_WOB]),
            tob=float(s.bit[kern.B_TOB]),
            surface_torque=float(surface_torque),
            top_drive_speed=float(s.v[DOF["theta_x"]]),
            top_drive_speed_cmd=float(s.commands[kern.C_SPEED]),
            motor_torque=float(s.drive[kern.D_MOTOR]),
            hook_load=float(s.commands[kern.C_HOOK]),
            depth_of_cut=float(s.bit[kern.B_DOC]),
            rop=float(s.v[self._bit_u]),
            bit_depth=cfg.well.vertical_length + m.length + u_bit - float(self._initial.q[self._bit_u]),
            regime=BitRegime(int(s.bit[kern.B_REGIME])),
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
