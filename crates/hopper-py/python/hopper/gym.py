"""Gymnasium environments of the hopper: one step is one leg step (one motor cycle).

``import hopper.gym`` registers ``hopper/Hop-v0``; write it as Gymnasium 1.x asks, so that no
linter drops the import as unused::

    import gymnasium
    import hopper.gym

    gymnasium.register_envs(hopper.gym)
    env = gymnasium.make("hopper/Hop-v0")

``gymnasium.make("hopper.gym:hopper/Hop-v0")`` imports it for you. (Gymnasium 1.x no longer
loads ``gymnasium.envs`` entry-point plugins, so there is no way to register on install alone.)
Needs the ``gym`` extra (``pip install "hopper-sim[gym]"``; from source
``"./crates/hopper-py[gym]"``).

**Versions.** ``Hop-v0`` is the environment as documented here. A change after which returns of
an agent trained on it would no longer mean the same makes it ``Hop-v1`` (and ``-v0`` stays
registered, unchanged, as long as it can be built): the observation's entries, order, units or
bounds; the action space or how an action maps to Hz; the reward (Δx, ``fail_reward``); the
termination or truncation rules or their defaults (``max_steps``); the default robot, terrain
or start; or the dynamics (MODEL.md, the integrator's tolerances) beyond rounding. Extra info
keys, new keyword arguments whose defaults keep the old behaviour, speed and error messages do
not change the version.

- **Action**: the next cycle's hip frequency. ``Discrete(n)`` over ``actions_hz`` (default the
  paper's 1.5, 1.7, …, 3.3 Hz); ``continuous=True`` gives ``Box(-1, 1, (1,))`` mapped linearly
  onto 1.5–3.5 Hz (ω = 2.5 + a).
- **Observation**: ``hopper_core::observe`` (one definition for every user), a float64 ``Box``:
  foot clearance above the ground under the foot (m, [−0.5, 1.5]), ẋ, ẏ (m/s, ±10), θ1 (rad,
  ±π), θ2 (rad, [0, π]), θ̇1, θ̇2 (rad/s, ±500), then the ground height at each ``ahead``
  distance (m, default 0.1…0.5) in front of the foot minus the foot's height (m, ±2); values
  are clipped to the bounds. ``observation_names`` lists them. At reset θ̇1 reads 0: the first
  cycle's frequency sets the hip's start rate (MODEL.md §5). With ``history=k`` (0–8, default
  0) the vector goes on with the last ``k`` cycles, newest first: the seven state entries at
  that cycle's start and the frequency it played (``past1_foot_clearance`` … ``past1_omega_hz``,
  Hz in [0, 100]), zeros for cycles not yet run: what a policy needs to tell, from its own
  past, a robot that differs from the one it was trained on.
- **Reward**: the cycle's forward progress Δx (m), so a return is the distance travelled; the
  failing step gets ``fail_reward`` (−5, eq. 7) instead. ``terminated`` on any failure of
  MODEL.md §4, ``truncated`` after ``max_steps`` cycles (default 50).
- **Info** after a step: the cycle record ``cycle`` (1-based), ``omega_hz``, ``t_start``,
  ``t_end``, ``touchdown_s``, ``liftoff_s`` (s), ``apex_height_m`` (m), ``gait`` (1 or 2),
  ``failure`` (the reason) (each left out where the cycle had none), ``distance`` (m since
  the start), and the integrator's counters ``rhs_evals``, ``accepted``, ``rejected``,
  ``segments`` (totals for the episode).
- **Reset options** (constructor keywords set their defaults): ``robot`` (preset name,
  :class:`hopper.Robot` or a TOML path), ``terrain`` (:class:`hopper.Terrain`, a TOML path,
  ``"flat"`` or ``"random"``: drawn by :meth:`hopper.Terrain.random` with ``terrain_random``'s
  settings and a seed from the env's own RNG), ``y0`` (m), ``xdot0`` (m/s), and
  ``robot_distribution`` (domain randomisation: a :class:`hopper.RobotDistribution` or its TOML
  path, None for none): each reset then plays on a robot drawn from it around ``robot``, with a
  seed from the env's own RNG, so the same ``reset(seed=...)`` gives the same robots in turn.
  ``info["robot"]`` at reset is the :class:`hopper.Robot` drawn, ``info["robot_seed"]`` its seed
  (``RobotDistribution.sample(robot_seed)``); ``expert_action`` plans on it (a privileged
  teacher: the observation does not show it).

:class:`HopVectorEnv` steps ``num_envs`` of them in one Rust call with the GIL released, on a
pool of ``threads`` threads, and returns exactly what ``SyncVectorEnv`` over ``HopEnv`` returns.
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from typing import Any, ClassVar

import gymnasium
import numpy as np
from gymnasium import spaces
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from . import _hopper
from ._hopper import Robot, RobotDistribution, Terrain

__all__ = ["DEFAULT_AHEAD_M", "PAPER_ACTIONS_HZ", "HopEnv", "HopVectorEnv"]

PAPER_ACTIONS_HZ: tuple[float, ...] = tuple(_hopper.PAPER_ACTIONS_HZ)
"""The paper's ten hip frequencies, Hz."""
DEFAULT_AHEAD_M: tuple[float, ...] = (0.1, 0.2, 0.3, 0.4, 0.5)
"""Where the observation reads the ground ahead of the foot, m."""
_OPTION_KEYS = ("robot", "terrain", "y0", "xdot0", "robot_distribution")
_PRESETS = ("paper", "calibrated")


def _robot(value: Any) -> Robot:
    if isinstance(value, Robot):
        return value
    if isinstance(value, str) and value in _PRESETS:
        return Robot.preset(value)
    if isinstance(value, (str, os.PathLike)):
        return Robot.from_toml(os.fspath(value))
    raise TypeError(
        f"robot: expected a preset name {_PRESETS}, a hopper.Robot or a TOML path, got {type(value).__name__}"
    )


def _distribution(value: Any) -> RobotDistribution | None:
    if value is None or isinstance(value, RobotDistribution):
        return value
    if isinstance(value, (str, os.PathLike)):
        return RobotDistribution.from_toml(os.fspath(value))
    raise TypeError(
        f"robot_distribution: expected a hopper.RobotDistribution, a TOML path or None, got {type(value).__name__}"
    )


class _Config:
    """The settings shared by :class:`HopEnv` and :class:`HopVectorEnv`, checked once."""

    def __init__(
        self,
        continuous: bool,
        actions_hz: Sequence[float],
        max_steps: int,
        fail_reward: float,
        ahead: Sequence[float],
        robot: Any,
        terrain: Any,
        terrain_random: dict[str, Any] | None,
        y0: float,
        xdot0: float,
        robot_distribution: Any = None,
        history: int = 0,
    ) -> None:
        if not isinstance(continuous, (bool, np.bool_)):
            raise TypeError(f"continuous = {continuous!r}: expected True or False")
        self.continuous = bool(continuous)
        self.actions_hz = tuple(float(w) for w in actions_hz)
        if not self.actions_hz or not all(0.0 < w <= 100.0 for w in self.actions_hz):
            raise ValueError(f"actions_hz = {list(actions_hz)}: expected frequencies in (0, 100] Hz")
        if isinstance(max_steps, bool) or not isinstance(max_steps, (int, np.integer)) or not 1 <= max_steps <= 100_000:
            raise ValueError(f"max_steps = {max_steps!r}: expected an int in 1..=100000")
        self.max_steps = int(max_steps)
        self.fail_reward = float(fail_reward)
        if not math.isfinite(self.fail_reward):
            raise ValueError(f"fail_reward = {fail_reward}: must be a finite number")
        self.ahead = [float(d) for d in ahead]
        if isinstance(history, bool) or not isinstance(history, (int, np.integer)) or not 0 <= history <= 8:
            raise ValueError(f"history = {history!r}: expected an int in 0..=8 (past cycles observed)")
        self.history = int(history)
        self.terrain_random = dict(terrain_random or {})
        if "seed" in self.terrain_random:
            raise ValueError("terrain_random: 'seed' comes from the env's RNG; give reset(seed=...) instead")
        Terrain.random(seed=0, **self.terrain_random)  # refuse bad settings now, not at reset
        self.robot = Robot() if robot is None else _robot(robot)
        self.robot_distribution = _distribution(robot_distribution)
        self.terrain_spec = terrain
        self.terrain = self._terrain(terrain, None)
        self.y0 = self._number("y0", y0)
        self.xdot0 = self._number("xdot0", xdot0)

    def episodes(self, n: int, threads: int | None) -> _hopper.Episodes:
        """``n`` Rust episode slots observing what these settings say."""
        return _hopper.Episodes(n, self.ahead, threads=threads, history=self.history)

    @staticmethod
    def _number(key: str, value: Any) -> float:
        if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.floating, np.integer)):
            raise TypeError(f"{key}: expected a number, got {type(value).__name__}")
        return float(value)

    def _terrain(self, spec: Any, rng: np.random.Generator | None) -> Terrain | None:
        """The terrain of a spec; ``"random"`` draws one from ``rng`` (None: not yet)."""
        if spec is None or (isinstance(spec, str) and spec == "flat"):
            return Terrain.flat()
        if isinstance(spec, Terrain):
            return spec
        if isinstance(spec, str) and spec == "random":
            return None if rng is None else self.random_terrain(rng)
        if isinstance(spec, (str, os.PathLike)):
            return Terrain.from_toml(os.fspath(spec))
        raise TypeError(
            f"terrain: expected a hopper.Terrain, a TOML path, 'flat' or 'random', got {type(spec).__name__}"
        )

    def resolve(self, options: dict[str, Any] | None, rng: np.random.Generator) -> dict[str, Any]:
        """The robot, terrain and start of an episode: ``options`` over the defaults."""
        options = dict(options or {})
        unknown = sorted(set(options) - set(_OPTION_KEYS))
        if unknown:
            raise ValueError(f"options: unknown key(s) {unknown}; expected some of {list(_OPTION_KEYS)}")
        robot = self.robot if options.get("robot") is None else _robot(options["robot"])
        dist = (
            _distribution(options["robot_distribution"])
            if "robot_distribution" in options
            else self.robot_distribution
        )
        robot_seed = None
        if dist is not None:
            robot_seed = int(rng.integers(0, 2**63))
            robot = dist.sample(robot_seed, 0, robot=robot)
        spec = options.get("terrain")
        if spec is None:
            terrain = self.terrain if self.terrain is not None else self._terrain(self.terrain_spec, rng)
        else:
            terrain = self._terrain(spec, rng)
        return {
            "robot": robot,
            "robot_seed": robot_seed,
            "terrain": terrain,
            "y0": self._number("y0", options.get("y0", self.y0)),
            "xdot0": self._number("xdot0", options.get("xdot0", self.xdot0)),
        }

    def random_terrain(self, rng: np.random.Generator) -> Terrain:
        seed = int(rng.integers(0, 2**63))
        return Terrain.random(seed=seed, **self.terrain_random)

    def action_space(self) -> spaces.Space:
        if self.continuous:
            return spaces.Box(-1.0, 1.0, (1,), dtype=np.float32)
        return spaces.Discrete(len(self.actions_hz))

    def omega(self, action: Any, name: str = "action") -> float:
        """The frequency (Hz) of an action, or ValueError naming it."""
        shown = repr(action.item()) if isinstance(action, np.generic) else repr(action)
        if self.continuous:
            try:
                a = np.asarray(action, dtype=np.float64)
            except (TypeError, ValueError):
                raise ValueError(f"{name} = {shown}: expected one number in [-1, 1]") from None
            if a.size != 1 or a.ndim > 1 or not np.isfinite(a).all() or abs(float(a.ravel()[0])) > 1.0:
                raise ValueError(f"{name} = {shown}: expected one finite number in [-1, 1] (shape (1,))")
            return 2.5 + float(a.ravel()[0])
        if isinstance(action, (bool, np.bool_)):
            # ValueError, as for every action outside the space, whatever its type.
            raise ValueError(f"{name} = {shown}: expected an int in 0..{len(self.actions_hz) - 1}, got a bool")  # noqa: TRY004
        a = np.asarray(action)
        if a.shape != () or not np.issubdtype(a.dtype, np.integer) or not 0 <= int(a) < len(self.actions_hz):
            raise ValueError(f"{name} = {shown}: expected an int in 0..{len(self.actions_hz) - 1}")
        return self.actions_hz[int(a)]

    def reward(self, out: dict[str, Any], j: int) -> float:
        return self.fail_reward if bool(out["failed"][j]) else float(out["delta_x"][j])


def _step_info(out: dict[str, Any], j: int, omega: float) -> dict[str, Any]:
    """The info dict of row ``j`` of an ``Episodes.step`` result."""
    info: dict[str, Any] = {"cycle": int(out["cycle"][j]), "omega_hz": omega}
    for key in ("t_start", "t_end"):
        info[key] = float(out[key][j])
    # Left out where the cycle had none: a NaN would make equal infos compare unequal, and a
    # missing key is what vector infos mask (``_key``).
    for key in ("touchdown_s", "liftoff_s", "apex_height_m"):
        v = float(out[key][j])
        if not math.isnan(v):
            info[key] = v
    if out["gait"][j]:
        info["gait"] = int(out["gait"][j])
    if out["failure"][j]:
        info["failure"] = out["failure"][j]
    info["distance"] = float(out["distance"][j])
    for key in ("rhs_evals", "accepted", "rejected", "segments"):
        info[key] = int(out[key][j])
    return info


def _reset_info(ep: dict[str, Any]) -> dict[str, Any]:
    """The info dict of a reset: the robot drawn, where a distribution drew one."""
    if ep["robot_seed"] is None:
        return {}
    return {"robot": ep["robot"], "robot_seed": ep["robot_seed"]}


def _observation_space(episodes: _hopper.Episodes) -> spaces.Box:
    lo, hi = episodes.observation_bounds()
    return spaces.Box(lo, hi, dtype=np.float64)


class HopEnv(gymnasium.Env):
    """The hopper as a Gymnasium environment: one step is one leg step (see the module doc)."""

    metadata: ClassVar[dict[str, Any]] = {"render_modes": ["rgb_array"], "render_fps": 2}

    def __init__(
        self,
        render_mode: str | None = None,
        continuous: bool = False,
        actions_hz: Sequence[float] = PAPER_ACTIONS_HZ,
        max_steps: int = 50,
        fail_reward: float = -5.0,
        ahead: Sequence[float] = DEFAULT_AHEAD_M,
        robot: Any = None,
        terrain: Any = None,
        terrain_random: dict[str, Any] | None = None,
        y0: float = 0.03,
        xdot0: float = 0.0,
        robot_distribution: Any = None,
        history: int = 0,
    ) -> None:
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode = {render_mode!r}: expected None or 'rgb_array'")
        self.render_mode = render_mode
        self._cfg = _Config(
            continuous,
            actions_hz,
            max_steps,
            fail_reward,
            ahead,
            robot,
            terrain,
            terrain_random,
            y0,
            xdot0,
            robot_distribution,
            history,
        )
        self._episodes = self._cfg.episodes(1, threads=1)
        self.observation_names: list[str] = self._episodes.observation_names()
        self.observation_space = _observation_space(self._episodes)
        self.action_space = self._cfg.action_space()
        self._episode: dict[str, Any] | None = None
        self._omegas: list[float] = []
        self._steps = 0
        self._over = True

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        ep = self._cfg.resolve(options, self.np_random)
        obs = self._episodes.reset(0, ep["robot"], ep["terrain"], ep["y0"], ep["xdot0"])
        self._episode, self._omegas, self._steps, self._over = ep, [], 0, False
        self._expert: _hopper.ModelPredictive | None = None
        return obs, _reset_info(ep)

    def expert_action(self) -> int:
        """The model-predictive controller's action from the current state (an index into
        ``actions_hz``), for imitation learning: it plans with the episode's robot over its
        whole terrain among the env's ``actions_hz``, and one controller is kept through the
        episode so its search tree is reused from step to step. Discrete envs only."""
        if self._episode is None:
            raise RuntimeError("HopEnv.expert_action: call reset() first")
        if self._cfg.continuous:
            raise TypeError("HopEnv.expert_action: the controller chooses among actions_hz; use a discrete env")
        if self._expert is None:
            actions = ", ".join(repr(float(a)) for a in self._cfg.actions_hz)
            ep = self._episode
            self._expert = _hopper.ModelPredictive(ep["robot"], ep["terrain"], f"actions_hz = [{actions}]\n")
        cycle, state = self._episodes.state(0)
        return int(self._expert.decide(cycle, state.tolist()))

    def step(self, action: Any):
        if self._episode is None:
            raise RuntimeError("HopEnv.step: call reset() first")
        if self._over:
            raise RuntimeError("HopEnv.step: the episode has ended (terminated or truncated); call reset()")
        omega = self._cfg.omega(action)
        out = self._episodes.step(np.array([omega]), np.array([True]))
        self._omegas.append(omega)
        self._steps += 1
        terminated = bool(out["failed"][0])
        truncated = not terminated and self._steps >= self._cfg.max_steps
        self._over = terminated or truncated
        return out["obs"][0], self._cfg.reward(out, 0), terminated, truncated, _step_info(out, 0, omega)

    @property
    def frequencies(self) -> list[float]:
        """The frequencies (Hz) of the cycles run since the last reset."""
        return list(self._omegas)

    def __getstate__(self) -> dict[str, Any]:
        """Pickling and ``copy.deepcopy``: everything but the Rust stepper, which
        ``__setstate__`` rebuilds by replaying the episode's cycles (the simulation is
        deterministic, so the copy's next step is the original's), and the expert's controller,
        which the copy makes anew when asked (its kept search tree saves work, not choices)."""
        return {k: v for k, v in self.__dict__.items() if k not in ("_episodes", "_expert")}

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)
        self._expert = None
        self._episodes = self._cfg.episodes(1, threads=1)
        ep = self._episode
        if ep is not None:
            self._episodes.reset(0, ep["robot"], ep["terrain"], ep["y0"], ep["xdot0"])
            for omega in self._omegas:
                self._episodes.step(np.array([omega]), np.array([True]))

    def render(self) -> np.ndarray | None:
        """``rgb_array``: the stick figure of the last cycle over the terrain (an H × W × 3 uint8
        array), drawn by :func:`hopper.figures.stick_figure` from a rerun of the episode."""
        if self.render_mode is None or self._episode is None:
            return None
        import hopper
        from hopper import figures

        ep = self._episode
        omegas = self._omegas or [self._cfg.actions_hz[0]]
        run = hopper.simulate(
            omegas, ep["robot"], ep["terrain"], ep["y0"], ep["xdot0"], sample_rate=200.0, record_events=False
        )
        last = run.cycles[-1]
        t_range = (last["t_start"], last["t_end"]) if self._omegas else (0.0, 0.0)
        fig = figures.stick_figure(run, every=0.02, t_range=t_range)
        fig.set_size_inches(8.0, 4.0)
        fig.canvas.draw()
        return np.asarray(fig.canvas.buffer_rgba())[..., :3].copy()


class HopVectorEnv(VectorEnv):
    """``num_envs`` :class:`HopEnv` stepped together in one Rust call (GIL released, ``threads``
    threads; None: one per core). Autoreset mode ``NEXT_STEP``, as ``SyncVectorEnv``'s default:
    the step after an environment ends resets it (its action ignored) and returns its reset
    observation with reward 0. Every other keyword is :class:`HopEnv`'s."""

    metadata: ClassVar[dict[str, Any]] = {"autoreset_mode": AutoresetMode.NEXT_STEP, "render_modes": []}

    def __init__(
        self, num_envs: int, threads: int | None = None, render_mode: str | None = None, **kwargs: Any
    ) -> None:
        if render_mode is not None:
            raise ValueError(f"render_mode = {render_mode!r}: HopVectorEnv does not render; render a HopEnv")
        if isinstance(num_envs, bool) or not isinstance(num_envs, (int, np.integer)) or num_envs < 1:
            raise ValueError(f"num_envs = {num_envs!r}: expected an int >= 1")
        self.num_envs = int(num_envs)
        self._cfg = _Config(**{**_HOP_DEFAULTS, **kwargs})
        self._episodes = self._cfg.episodes(self.num_envs, threads=threads)
        self.observation_names: list[str] = self._episodes.observation_names()
        self.single_observation_space = _observation_space(self._episodes)
        self.single_action_space = self._cfg.action_space()
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.render_mode = None
        self._rngs: list[np.random.Generator | None] = [None] * self.num_envs
        self._obs = np.zeros((self.num_envs, len(self.observation_names)))
        self._steps = np.zeros(self.num_envs, dtype=np.int64)
        self._autoreset = np.zeros(self.num_envs, dtype=np.bool_)
        self._begun = False

    def _reset_one(self, i: int, seed: int | None, options: dict[str, Any] | None) -> dict[str, Any]:
        # The same RNG a HopEnv would have: seeded at reset(seed=...), else made once, lazily.
        if seed is not None or self._rngs[i] is None:
            self._rngs[i], _ = seeding.np_random(seed)
        ep = self._cfg.resolve(options, self._rngs[i])
        self._obs[i] = self._episodes.reset(i, ep["robot"], ep["terrain"], ep["y0"], ep["xdot0"])
        self._steps[i] = 0
        self._autoreset[i] = False
        return _reset_info(ep)

    def reset(self, *, seed: int | Sequence[int | None] | None = None, options: dict[str, Any] | None = None):
        if seed is None:
            seeds: list[int | None] = [None] * self.num_envs
        elif isinstance(seed, (int, np.integer)):
            seeds = [int(seed) + i for i in range(self.num_envs)]
        else:
            seeds = list(seed)
            if len(seeds) != self.num_envs:
                raise ValueError(f"seed: expected {self.num_envs} seeds, got {len(seeds)}")
        options = dict(options or {})
        mask = options.pop("reset_mask", None)
        if mask is None:
            mask = np.ones(self.num_envs, dtype=np.bool_)
        elif not isinstance(mask, np.ndarray) or mask.shape != (self.num_envs,) or mask.dtype != np.bool_:
            raise ValueError(f"options['reset_mask']: expected a bool array of shape ({self.num_envs},)")
        infos: dict[str, Any] = {}
        for i in np.flatnonzero(mask):
            infos = self._add_info(infos, self._reset_one(int(i), seeds[i], options), int(i))
        self._begun = True
        return self._obs.copy(), infos

    def step(self, actions: Any):
        if not self._begun:
            raise RuntimeError("HopVectorEnv.step: call reset() first")
        actions = np.asarray(actions)
        if len(actions) != self.num_envs:
            raise ValueError(f"actions: expected {self.num_envs} actions, got {len(actions)}")
        omegas = np.zeros(self.num_envs)
        active = ~self._autoreset
        for i in np.flatnonzero(active):
            omegas[i] = self._cfg.omega(actions[i], name=f"actions[{i}]")
        rewards = np.zeros(self.num_envs)
        terminated = np.zeros(self.num_envs, dtype=np.bool_)
        truncated = np.zeros(self.num_envs, dtype=np.bool_)
        out = self._episodes.step(omegas, active) if active.any() else None
        infos: dict[str, Any] = {}
        j = 0
        for i in range(self.num_envs):
            if not active[i]:
                infos = self._add_info(infos, self._reset_one(i, None, None), i)
                continue
            assert out is not None
            self._obs[i] = out["obs"][j]
            rewards[i] = self._cfg.reward(out, j)
            self._steps[i] += 1
            terminated[i] = bool(out["failed"][j])
            truncated[i] = not terminated[i] and self._steps[i] >= self._cfg.max_steps
            infos = self._add_info(infos, _step_info(out, j, float(omegas[i])), i)
            j += 1
        self._autoreset = terminated | truncated
        return self._obs.copy(), rewards, terminated, truncated, infos


_HOP_DEFAULTS: dict[str, Any] = {
    "continuous": False,
    "actions_hz": PAPER_ACTIONS_HZ,
    "max_steps": 50,
    "fail_reward": -5.0,
    "ahead": DEFAULT_AHEAD_M,
    "robot": None,
    "terrain": None,
    "terrain_random": None,
    "y0": 0.03,
    "xdot0": 0.0,
    "robot_distribution": None,
    "history": 0,
}

gymnasium.register(
    id="hopper/Hop-v0",
    entry_point="hopper.gym:HopEnv",
    vector_entry_point="hopper.gym:HopVectorEnv",
)
