"""Type stub of ``hopper._hopper``, the compiled half of :mod:`hopper` (hand-written; a test
checks it names what the module holds). Units: m, s, rad, N; frequencies in Hz."""

# pdoc executes the stub to render the API docs: annotations naming later classes stay strings.
from __future__ import annotations

import os
from typing import Any, Callable, ClassVar, Mapping, Optional, Sequence, Union

import numpy as np
import numpy.typing as npt

__version__: str

# The schema tag of every document hopper writes (``doc["schema"]``).
SIM_SCHEMA: str
CAMPAIGN_SCHEMA: str
CAMPAIGN_SCHEMAS: list[str]
# The older tags still read, each with the current tag of its kind (hopper.return_map/1: hopper.return-map/2).
OLDER_SCHEMAS: dict[str, str]
RETURN_MAP_SCHEMA: str
SWEEP_SCHEMA: str
FIXED_POINTS_SCHEMA: str
STUDY_SCHEMA: str
SCORECARD_SCHEMA: str
LINEAR_SCHEMA: str
GENERALIZATION_SCHEMA: str
ROBUSTNESS_SCHEMA: str
PAPER_ACTIONS_HZ: list[float]

_Path = Union[str, os.PathLike[str]]
_LearnerConfig = Union[Mapping[str, Any], str, os.PathLike[str], None]

class SimulationError(RuntimeError):
    """The integrator could not go on (step-size underflow, non-finite state, chattering events)."""

# --- robot and ground -------------------------------------------------------------------------

class Robot:
    """The robot's parameters; ``Robot(**overrides)`` starts from the default preset
    (``mb=0.6``, ``knee.flex_stop_deg=115`` …; ValueError for an unknown or bad value)."""

    def __init__(self, **overrides: Union[float, int, bool, str, None]) -> None: ...
    @staticmethod
    def preset(name: str) -> Robot:
        """A named preset: "paper" or "calibrated"."""
    @staticmethod
    def from_toml(path: _Path, preset: Optional[str] = None) -> Robot:
        """Reads ``robot.toml``; its keys override ``preset`` (None: the file's own ``preset``
        key, else the default preset). OSError if unreadable, ValueError naming the path if bad."""
    @staticmethod
    def from_toml_str(text: str, preset: Optional[str] = None) -> Robot: ...
    def replace(self, **overrides: Union[float, int, bool, str, None]) -> Robot:
        """A copy with some parameters changed."""
    def to_json(self) -> str:
        """Every parameter as JSON, grouped in sections as in ``robot.toml``."""
    def to_dict(self) -> dict[str, Any]:
        """Every parameter, grouped in sections (added by the :mod:`hopper` package)."""

class RobotDistribution:
    """A seeded robot distribution for domain randomisation (``[[parameter]]`` tables of robot
    keys, each a ``scale`` or absolute ``value`` drawn ``uniform = [low, high]`` or
    ``normal = [mean, sd]``) around a nominal robot (default: the default preset). ValueError
    naming the parameter and the key or bound."""

    def __init__(self, text: str, robot: Optional[Robot] = None) -> None: ...
    @staticmethod
    def from_toml(path: _Path, robot: Optional[Robot] = None) -> RobotDistribution: ...
    def sample(self, seed: int, index: int = 0, robot: Optional[Robot] = None) -> Robot:
        """Robot ``index`` of ``seed``: the same robot on any machine (``robot`` replaces the
        nominal one)."""
    def draws(self, seed: int, index: int = 0) -> list[float]:
        """One draw per parameter, in the file's order."""
    @property
    def robot(self) -> Robot:
        """The nominal robot."""
    def to_json(self) -> str: ...

class Terrain:
    """Piecewise-constant ground: level 0, then edges ``(x, height)`` in m."""

    @staticmethod
    def flat() -> Terrain: ...
    @staticmethod
    def edges(edges: Sequence[tuple[float, float]], name: str = "edges") -> Terrain:
        """From each edge's ``x`` (m) on, the ground is at its ``height`` (m)."""
    @staticmethod
    def steps(steps: Sequence[tuple[float, float]], name: str = "steps") -> Terrain:
        """:meth:`edges` by its older name."""
    @staticmethod
    def three_steps(height: float) -> Terrain:
        """Fig. 7's course: three steps of ``height`` m at x = 0.6, 1.2, 1.8 m."""
    @staticmethod
    def random(
        seed: int = 0,
        kind: str = "mixed",
        count: Optional[int] = None,
        max_height: Optional[float] = None,
        min_gap: Optional[float] = None,
        max_gap: Optional[float] = None,
        start: Optional[float] = None,
        height: Optional[float] = None,
    ) -> Terrain:
        """The seeded generator's terrain, as ``hopper terrain random`` with the same settings:
        ``kind`` steps, stairs, pits, mixed or paper-steps; lengths in m; unset settings take the
        generator's defaults (count 5, max_height 0.03, gaps 0.3..0.8, start 0.5, height 0.02)."""
    def to_toml(self) -> str:
        """The terrain as ``terrain.toml`` text (what ``hopper terrain random --out`` writes)."""
    @staticmethod
    def from_toml(path: _Path) -> Terrain: ...
    @staticmethod
    def from_toml_str(text: str) -> Terrain: ...
    def height(self, x: float) -> float:
        """Ground height under ``x`` (m), m."""
    def to_json(self) -> str: ...
    def to_dict(self) -> dict[str, Any]:
        """The terrain: name and edges (added by the :mod:`hopper` package)."""

# --- simulation --------------------------------------------------------------------------------

class Episodes:
    """``num_envs`` episode slots advanced one motor cycle per :meth:`step`, all slots in one
    call with the GIL released; :mod:`hopper.gym` wraps it."""

    def __init__(
        self, num_envs: int, ahead: Sequence[float], threads: Optional[int] = None, history: int = 0
    ) -> None: ...
    def observation_names(self) -> list[str]: ...
    def observation_bounds(self) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]: ...
    def reset(self, i: int, robot: Robot, terrain: Terrain, y0: float, xdot0: float) -> npt.NDArray[np.float64]:
        """Starts slot ``i`` afresh; returns the observation before its first cycle."""
    def step(self, omegas: npt.NDArray[np.float64], active: npt.NDArray[np.bool_]) -> dict[str, Any]:
        """One cycle in every active slot at its frequency (Hz); arrays over the active slots."""
    def state(self, i: int) -> tuple[int, npt.NDArray[np.float64]]:
        """Slot ``i``'s cycles run so far and its state ``[x, y, θ1, θ2, ẋ, ẏ, θ̇1, θ̇2]``."""

class ModelPredictive:
    """The model-predictive controller planning with ``robot`` over ``terrain``; ``settings``
    is the TOML text of ``hopper simulate --mpc`` (None: the defaults)."""

    def __init__(self, robot: Robot, terrain: Terrain, settings: Optional[str] = None) -> None: ...
    def decide(self, cycle: int, state: Sequence[float]) -> int:
        """The index into ``actions_hz`` of cycle ``cycle``'s action from the observed state."""
    def shield(self, cycle: int, state: Sequence[float], proposed: int) -> tuple[int, bool]:
        """As the shield of another policy's action ``proposed`` (an index into ``actions_hz``):
        the action to play (``proposed`` unless the lookahead finds no way on after it, then the
        nearest that has one) and whether it overrode ``proposed``; it counts as the decision."""
    @property
    def actions_hz(self) -> list[float]: ...
    @property
    def depth(self) -> int:
        """Its lookahead levels: motor cycles simulated ahead of each decision."""
    @property
    def planned_from(self) -> Optional[list[float]]:
        """The state its last decision planned from: with a ``[filter]`` in its settings the
        filter's estimate, else the state observed (None before its first decision)."""
    def played_elsewhere(self, omega_hz: float) -> None:
        """The last cycle was played at ``omega_hz`` Hz, not at its choice."""
    def reset(self) -> None:
        """Forgets the kept tree (a new episode begins)."""
    def work(self) -> dict[str, int]:
        """``decisions``, ``cycles_simulated``, ``rhs_evals`` so far."""

def label_states(
    robot: Robot,
    terrains: Sequence[Terrain],
    episodes: Sequence[tuple[int, int, Sequence[Sequence[float]]]],
    settings: Optional[str] = None,
    jobs: Optional[int] = None,
) -> tuple[list[npt.NDArray[np.int64]], dict[str, int]]:
    """The controller's action for each cycle-start state of each ``(terrain_index,
    first_cycle, states)`` episode, one controller per episode, on ``jobs`` threads."""

def benchmark_protocol(
    train_seeds: tuple[int, int] = (0, 99),
    test_seeds: tuple[int, int] = (1000, 1099),
    max_height_m: float = 0.05,
    max_cycles: int = 50,
) -> dict[str, Any]:
    """The generalisation benchmark's terrains and starts (:func:`hopper.benchmark_protocol`,
    whose ``protocol`` is still JSON text here)."""

def dagger_rollouts(
    robots: Sequence[Robot],
    terrains: Sequence[Terrain],
    episodes: Sequence[tuple[int, float, float, int, int]],
    student: Optional[str] = None,
    beta: float = 1.0,
    expert: bool = True,
    settings: Optional[str] = None,
    seed: int = 0,
    max_cycles: int = 50,
    ahead_m: Sequence[float] = (),
    history_cycles: int = 0,
    shield: bool = False,
    jobs: Optional[int] = None,
    progress: Optional[str] = None,
) -> dict[str, Any]:
    """DAgger's rollouts (:mod:`hopper.dagger`): each ``(terrain_index, y0, xdot0, plant_index,
    expert_index)`` episode played by the ``student`` network (a ``hopper.mlp/3`` ``policy`` as
    JSON) mixed with the controller (the expert's action where the cycle's draw is below
    ``beta``), every cycle-start state labelled with the expert's action, its observation
    reading ``ahead_m`` and the last ``history_cycles`` cycles as played; per-cycle arrays
    ``episode``, ``cycle``, ``states``, ``observations``, ``labels``, ``played``, the expert's
    score of every action at each labelled state (``score_cycles``, ``score_next``,
    ``score_progress_m``, n_labels × actions), per-episode ``cycles``, ``distance``, ``outcome``,
    and the expert's ``work``. With ``shield`` the expert also plays its own action wherever the
    student's would not survive its whole lookahead, and ``shielded`` (bool, per cycle) says where."""

def write_output(path: _Path, contents: bytes, schemas: Sequence[str] = (), force: bool = False) -> None:
    """Writes ``contents`` to ``path`` as hopper writes outputs: locked, refusing a file that is
    not a document of one of ``schemas`` unless ``force``, atomically. OSError naming the path."""

class SimResult:
    """One simulation; :func:`hopper.simulate` wraps it."""

    def to_json(self) -> str:
        """The ``hopper.sim/2`` document, byte-identical to ``hopper simulate --out``."""
    def records_json(self) -> str:
        """Events, cycles, outcome and counters as JSON."""
    def array(self, name: str) -> npt.NDArray[Any]:
        """One trajectory array (``t`` s, ``x``/``y`` m, ``theta1``/``theta2`` rad, … ``mode`` uint8)."""

def simulate(
    omegas: Sequence[float],
    robot: Optional[Robot] = None,
    terrain: Optional[Terrain] = None,
    y0: float = 0.03,
    xdot0: float = 0.0,
    sample_rate: Optional[float] = 500.0,
    record_events: bool = True,
) -> SimResult:
    """Simulates ``omegas`` (Hz per motor cycle) from an apex ``y0`` m up at ``xdot0`` m/s."""

# --- analyses ----------------------------------------------------------------------------------

class Document:
    """An analysis document (``hopper.return-map/2``, ``hopper.sweep/2``, ``hopper.fixed-points/2``)."""

    @property
    def schema(self) -> str: ...
    def to_json(self) -> str:
        """Byte-identical to the CLI's ``--out`` file for the same request."""
    def save(self, path: _Path, force: bool = False) -> None:
        """Atomic write under the output's lock; FileExistsError over a file of another kind
        unless ``force``."""

def scorecard(
    robot: Optional[Robot] = None,
    random: int = 1000,
    first: int = 0,
    return_map: bool = True,
    resamples: int = 0,
    seed: int = 0,
    jobs: Optional[int] = None,
) -> str:
    """The scorecard, its margins and bootstrap confidence as JSON (GIL released)."""

def study_robustness(
    robot: Optional[Robot] = None,
    variants_toml: Optional[str] = None,
    policies: Sequence[tuple[str, str]] = ...,
    mpc: bool = True,
    mpc_toml: Optional[str] = None,
    adapt: bool = False,
    adapt_toml: Optional[str] = None,
    test_seeds: tuple[int, int] = (1000, 1099),
    max_height: float = 0.05,
    max_cycles: int = 50,
    jobs: Optional[int] = None,
    shielded: Sequence[tuple[str, str]] = ...,
    adapt_shielded: Sequence[tuple[str, str]] = ...,
) -> str:
    """The ``hopper.robustness/2`` document as JSON (GIL released)."""

def study_generalization(
    robot: Optional[Robot] = None,
    train_seeds: tuple[int, int] = (0, 99),
    test_seeds: tuple[int, int] = (1000, 1099),
    max_height: float = 0.05,
    max_cycles: int = 50,
    runs: int = 10,
    episodes: int = 100,
    feedback_episodes: int = 2000,
    retrain_terrains: int = 100,
    seed: int = 0,
    learner_toml: Optional[str] = None,
    policies: Sequence[tuple[str, str]] = ...,
    mpc: bool = True,
    mpc_toml: Optional[str] = None,
    reuse: Optional[str] = None,
    jobs: Optional[int] = None,
    shielded: Sequence[tuple[str, str]] = ...,
) -> str:
    """The ``hopper.generalization/5`` document as JSON, the CLI's bytes (GIL released)."""

def return_map(
    y0: Sequence[float],
    xdot0: Sequence[float],
    omega: Sequence[float],
    robot: Optional[Robot] = None,
    jobs: Optional[int] = None,
) -> Document:
    """One cycle from every apex of the grid ``y0`` (m) × ``xdot0`` (m/s) × ``omega`` (Hz)."""

def sweep(
    omega: Sequence[float],
    cycles: int = 50,
    robot: Optional[Robot] = None,
    terrain: Optional[Terrain] = None,
    y0: float = 0.03,
    xdot0: float = 0.0,
    jobs: Optional[int] = None,
) -> Document:
    """``cycles`` cycles (1..=100000) at each fixed ``omega`` (Hz) from apex ``y0`` m, ``xdot0`` m/s."""

def fixed_points(
    omega: Sequence[float],
    y0_starts: Sequence[float],
    xdot_starts: Sequence[float],
    robot: Optional[Robot] = None,
    jobs: Optional[int] = None,
) -> Document:
    """Fixed points at each ``omega`` (Hz) by Newton from ``y0_starts`` (m) × ``xdot_starts`` (m/s)."""

# --- campaigns ---------------------------------------------------------------------------------

class Campaign:
    """A ``hopper.campaign/5`` document (or an older ``/4``, ``/3``, ``/2`` or ``/1`` one); :class:`hopper.Campaign`
    wraps it."""

    @staticmethod
    def from_json(text: str) -> Campaign:
        """ValueError naming the field if not a campaign or not as hopper wrote it (digests)."""
    @staticmethod
    def load(path: _Path) -> Campaign:
        """OSError if unreadable, ValueError naming the path if not a campaign as hopper wrote it."""
    @staticmethod
    def from_runs(config: CampaignConfig, runs: Sequence[str]) -> Campaign:
        """Merges runs (JSON from :func:`run_one`, any order) into the campaign of ``config``."""
    def to_json(self) -> str:
        """Byte-identical to ``hopper optimize``'s file for the same inputs."""
    def save(self, path: _Path, force: bool = False) -> None:
        """Atomic write under the writers' lock; FileExistsError over another kind or campaign."""
    def config(self) -> CampaignConfig: ...
    def best_policy(self, run: Optional[int] = None) -> tuple[int, list[float], float]:
        """(run index, frequencies Hz, distance m) of run ``run``'s best episode (None: the
        campaign's best run), as ``hopper simulate --policy FILE#RUN`` picks it."""
    @property
    def partial(self) -> bool: ...
    @property
    def policy(self) -> str:
        """What the runs learn: ``"open_loop"`` or ``"feedback"``."""

class CampaignConfig:
    """A campaign's configuration, checked when made; pickles as its JSON (checked again)."""

    __hash__: ClassVar[None] = None  # type: ignore[assignment]  # compared by value, so unhashable
    def __init__(self, json: str) -> None:
        """Parses and checks :meth:`to_json`'s text (ValueError naming the field)."""
    def to_json(self) -> str:
        """The ``config`` of the campaign document."""
    @property
    def runs(self) -> int: ...
    @property
    def episodes(self) -> int: ...

def campaign_config(
    terrain: Union[Terrain, Sequence[Terrain], None] = None,
    robot: Optional[Robot] = None,
    runs: int = 100,
    episodes: int = 100,
    config: _LearnerConfig = None,
    seed: Optional[int] = None,
    y0: float = 0.03,
    xdot0: float = 0.0,
    policy: str = "open-loop",
) -> CampaignConfig:
    """The checked campaign configuration (seed None: 0; policy open-loop or feedback; several
    terrains: trained over all, the first the replay terrain)."""

def study_step_heights(heights: Sequence[float], config: CampaignConfig, jobs: Optional[int] = None) -> str:
    """The ``hopper.study/4`` document as JSON of the open-loop campaign ``config`` on three
    steps of each height (m), its runs on ``jobs`` threads (None: one per core), GIL released."""

def run_campaign(config: CampaignConfig, jobs: Optional[int] = None) -> Campaign:
    """Every run of ``config`` on ``jobs`` threads (None: one per core), GIL released."""

def run_one(config: CampaignConfig, index: int) -> str:
    """Run ``index`` of ``config`` on this thread, GIL released; the run as JSON."""

def split_run_spec(spec: str) -> tuple[str, Optional[int]]:
    """``FILE#RUN`` as (FILE, RUN); ``FILE`` alone as (FILE, None). ValueError for a bad ``#RUN``."""

def select_run(runs: Sequence[int], best_run: Optional[int], run: Optional[int] = None) -> int:
    """The list position of run index ``run`` among ``runs`` (a campaign's run indices in file
    order), or of ``best_run`` when ``run`` is None. ValueError if the campaign has no such run."""

def policy_info(text: str, run: Optional[int] = None) -> dict[str, Any]:
    """What the policy of a policy file's ``text`` is, as ``hopper simulate --policy`` reads it
    (run ``run`` of a campaign, None: its best run): ``kind`` (``open_loop``, ``feedback``,
    ``linear``), ``open_loop`` (the servo plays only those), ``omegas`` (Hz, when open-loop,
    else None), ``run`` (the campaign run, None for a file of one policy), and where it was
    recorded: ``robot`` (Robot), ``terrain`` (Terrain), ``start`` (``y0``, ``xdot0``) and
    ``distance`` (m, or None). ValueError naming the field for a bad file."""

def play_linear(
    policies: Sequence[Mapping[str, Any]],
    robot: Robot,
    terrains: Sequence[Terrain],
    y0: float,
    xdot0: float,
    max_cycles: int,
    threads: Optional[int] = None,
) -> dict[str, Any]:
    """Plays every linear policy of ``policies`` (each a ``hopper.linear/3`` file's ``policy``
    table) on every terrain of ``terrains`` from (``y0`` m, ``xdot0`` m/s) for at most
    ``max_cycles`` cycles, by the core's linear policy and its one play loop, in parallel on
    ``threads`` threads with the GIL released: ``cycles`` (cycles completed, int64, policies ×
    terrains), ``distance`` (m, the same shape) and ``status`` (lists of str). ValueError
    naming the field for a bad policy."""

def linear_document(
    policy: Mapping[str, Any],
    robot: Robot,
    terrain: Terrain,
    y0: float,
    xdot0: float,
    max_cycles: int,
    training: Mapping[str, Any],
) -> str:
    """The ``hopper.linear/3`` document (the JSON text the core writes) of ``policy`` trained as
    ``training`` records (``optimiser``, ``episodes``, ``settings``): its replay is the policy
    played by ``robot`` on ``terrain`` from (``y0``, ``xdot0``) for at most ``max_cycles``
    cycles, what ``hopper simulate --policy`` reproduces. ValueError naming the field."""

#: Most RK4 stage points one ``SwingingLeg.response`` may take.
HIP_RESPONSE_MAX_STAGES: int

def least_squares(
    fun: Callable[[npt.NDArray[np.float64]], npt.NDArray[np.float64]],
    x0: Sequence[float],
    *,
    lower: Sequence[float],
    upper: Sequence[float],
    scale: Sequence[float],
    step_abs: Sequence[float],
    step_rel: Sequence[float],
    iterations: int = 100,
    ftol: float = 1e-10,
    xtol: float = 1e-10,
) -> dict[str, Any]:
    """The core's least-squares fitter (``hopper_core::least_squares``, the one the adapting
    controller re-fits its model with): bounded Levenberg–Marquardt on the sum of squares of
    ``fun(x)`` (a 1-D float64 array, the same length at every point) from ``x0``, steps in units
    of ``scale``, forward differences of ``max(step_abs, step_rel·|x|)``, at most ``iterations``,
    stopping once an accepted step lowers the cost by at most ``ftol`` of itself or a step is
    shorter than ``xtol`` in units of scale. Returns ``x``, ``cost``, ``residuals``,
    ``iterations``, ``evaluations``. ValueError naming a bad setting; ``fun``'s exceptions
    propagate."""

class HipTarget:
    """Eq. 5 through a run of motor cycles as a function of time since the first began: held at
    its start value (rate 0) before it, the last cycle going on after it, clipped to
    ``[min_angle_rad, max_angle_rad]`` (rate 0 where clipped). ValueError naming a bad value."""

    def __init__(
        self,
        frequencies_hz: Sequence[float],
        amplitude_rad: float,
        offset_rad: float,
        phase_rad: float,
        min_angle_rad: float,
        max_angle_rad: float,
    ) -> None: ...
    def __call__(self, t: npt.NDArray[np.float64]) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
        """θd (rad) and θ̇d (rad/s) at the times ``t`` (s)."""

class SwingingLeg:
    """The leg of ``robot`` as a rigid pendulum about a held hip, its knee at the rest angle:
    inertia and gravity torque from eq. 1's mass matrix and gravity term there."""

    def __init__(self, robot: Robot) -> None: ...
    @property
    def inertia(self) -> float:
        """Inertia about the hip, kg·m²."""
    def gravity_torque(self, theta1: float) -> float:
        """Gravity torque about the hip at hip angle ``theta1`` (rad), N·m."""
    def stages(self, t: npt.NDArray[np.float64], kp: float, kd: float) -> int:
        """RK4 stage points a response at times ``t`` through gains ``kp``, ``kd`` takes."""
    def response(
        self,
        t: npt.NDArray[np.float64],
        target: HipTarget,
        kp: float,
        kd: float,
        delay_s: float,
        theta0: float,
    ) -> npt.NDArray[np.float64]:
        """θ1 (rad) at the times ``t`` (s, increasing) of the leg driven by ``target`` through
        gains ``kp`` (N·m/rad), ``kd`` (N·m·s/rad) and the delay ``delay_s`` (s), from rest at
        ``theta0`` (rad) at ``t[0]``; fixed-step RK4, the GIL released."""

def write_atomic(path: _Path, text: str, force: bool = False) -> None:
    """Writes the hopper document ``text`` to ``path`` as every hopper output is written: under
    the output's lock, over no file of another kind than ``text``'s schema unless ``force``
    (FileExistsError naming what it holds), atomically (a temporary file beside it, flushed,
    renamed over it). ValueError for a text that is no hopper document; OSError naming the path."""

def _cli_main(argv: list[str]) -> int:
    """Runs the ``hopper`` command line on ``argv`` (``argv[0]`` is the program name) and returns
    its exit status; the wheel's ``hopper`` console script. A campaign installs its own SIGINT
    handler for the rest of the process (Ctrl-C writes a checkpoint, exit status 130)."""

# --- the learner -------------------------------------------------------------------------------

class Rng:
    """The random stream of run ``run`` of campaign seed ``seed`` (ChaCha8, stream ``run``)."""

    def __init__(self, seed: int, run: int = 0) -> None: ...
    @property
    def seed(self) -> int: ...
    @property
    def run(self) -> int: ...
    @property
    def word_pos(self) -> int:
        """32-bit words of the stream used so far: with seed and run, the whole state."""
    @staticmethod
    def at(seed: int, run: int, word_pos: int) -> Rng:
        """The stream ``word_pos`` words in: a saved state restored."""
    def copy(self) -> Rng:
        """A copy in the same state."""

class Learner:
    """The Q-matrix learner of §IV.A; None keeps a field's default: ``actions_hz`` (Hz,
    1.5…3.3 by 0.2), ``max_cycles`` 50, ``alpha`` 0.5, ``gamma`` 0.9, ``epsilon`` 1.0, ``q_init``
    0, ``fail_reward`` −5 (m), ``rule`` "softmax" or "epsilon_greedy"; ``q`` resumes a saved Q
    (max_cycles × n_actions); ``max_steps`` is the old name of ``max_cycles``."""

    def __init__(
        self,
        actions_hz: Optional[Sequence[float]] = None,
        max_cycles: Optional[int] = None,
        alpha: Optional[float] = None,
        gamma: Optional[float] = None,
        epsilon: Optional[float] = None,
        q_init: Optional[float] = None,
        fail_reward: Optional[float] = None,
        rule: Optional[str] = None,
        q: Optional[Sequence[Sequence[float]]] = None,
        max_steps: Optional[int] = None,
    ) -> None: ...
    @property
    def config(self) -> dict[str, Any]: ...
    @property
    def actions_hz(self) -> list[float]: ...
    @property
    def max_cycles(self) -> int: ...
    @property
    def max_steps(self) -> int:
        """``max_cycles`` by its old name."""
    @property
    def n_actions(self) -> int: ...
    @property
    def q(self) -> npt.NDArray[np.float64]:
        """A read-only copy of Q, max_cycles × n_actions."""
    def propose(self, rng: Union[Rng, int], run: Optional[int] = None) -> npt.NDArray[np.int64]:
        """One action index per leg step (eq. 6); an int ``rng`` is a seed, ``run`` its stream."""
    def omegas(self, actions: Sequence[int]) -> npt.NDArray[np.float64]:
        """The actions' frequencies, Hz (IndexError for a bad index)."""
    def update(self, actions: Sequence[int], steps_completed: int, failed: bool, distance: float) -> None:
        """Learns from one episode (eq. 7–8); ``distance`` in m."""
    def probabilities(self, step: int) -> npt.NDArray[np.float64]:
        """The wheel of row ``step`` (IndexError unless 0 <= step < max_cycles)."""
    def copy(self) -> Learner: ...

def run_episode(
    omegas: Sequence[float],
    robot: Optional[Robot] = None,
    terrain: Optional[Terrain] = None,
    y0: float = 0.03,
    xdot0: float = 0.0,
) -> tuple[int, bool, float]:
    """One episode as a campaign runs it: ``(steps_completed, failed, distance_m)``."""

# --- the hip servo -----------------------------------------------------------------------------

class ServoError(OSError):
    """A servo or its serial port failed (no such port, port gone mid-stream, …)."""

class ServoTimeoutError(ServoError):
    """No reply within the reply timeout, after every retry."""

class ServoProtocolError(ServoError):
    """Replies stayed damaged or malformed, after every retry."""

class ServoFaultError(ServoError):
    """The servo reported an error."""

#: hopper-servo's protocol registry, one dict per protocol in its order: ``name``,
#: ``default_baudrate`` (bit/s), ``read_back`` (on by default) and ``address`` (the keyword of
#: :func:`hopper.servo.open` that gives its address, ``servo_id`` or ``channel``).
SERVO_PROTOCOLS: tuple[dict[str, Any], ...]

class ServoPort:
    """One servo on a serial port or a dry-run file; made by :func:`hopper.servo.open`."""

    def __init__(
        self,
        protocol: str,
        port: Optional[str],
        dry_run: Optional[_Path],
        baudrate: int,
        address: int,
        calibration_json: Optional[str],
        timeout_s: float,
        retries: int,
        read_back: bool,
        acks: bool,
    ) -> None: ...
    @property
    def description(self) -> str: ...
    @property
    def closed(self) -> bool: ...
    def play(
        self,
        frequencies_hz: Sequence[float],
        amplitude_rad: float,
        offset_rad: float,
        phase_rad: float,
        rate_hz: float,
        min_angle_rad: float,
        max_angle_rad: float,
        max_rate_rad_s: float,
    ) -> dict[str, Any]:
        """Plays eq. 5 through the policy; the run's samples and settings as a dict."""
    def read_position(self) -> Optional[tuple[int, float]]:
        """``(raw, theta1_rad)``, or None where it cannot be read."""
    def release(self) -> None:
        """Makes the servo safe now."""
    def close(self) -> None: ...
