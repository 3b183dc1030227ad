"""DAgger: students distilled from the model-predictive controller (docs/generalization.md).

``python -m hopper.dagger --out student.json`` (and :func:`dagger`, with the same arguments)
trains a small neural network to play what the controller would play, by DAgger (Ross, Gordon &
Bagnell 2011):

1. **Roll out** on the benchmark's training terrains (:func:`hopper.benchmark_protocol`; a
   share ``flat_share`` of the rollouts on flat ground) from starts drawn uniformly in
   y0 ∈ [0.02, 0.05] m × ẋ0 ∈ [0, 0.2] m/s (the benchmark's perturbed starts span the same box).
   Round 0 is the expert's own rollouts (behaviour cloning); in round i ≥ 1 each cycle plays the
   expert's action with probability β_i = ``beta_decay``^i, else the student of round i − 1.
2. **Label** every visited cycle-start state with the controller's action, and record its score
   of every action there (how many lookahead cycles the action's best branch survived, how many
   actions survive one more cycle after it, its predicted progress). The rollouts and the labels
   run in Rust, in parallel with the GIL released (:func:`hopper._hopper.dagger_rollouts`), the
   expert at the lookahead tolerance ``expert_rtol`` (recorded).
3. **Aggregate** every round's states, and **retrain** on them (``hidden`` units, ReLU, inputs
   standardised by the dataset's mean and standard deviation, ``random_state`` = the seed,
   single-threaded BLAS): with ``target="action"`` a scikit-learn ``MLPClassifier`` on the
   controller's action, with ``target="scores"`` an ``MLPRegressor`` with one output per action
   on :func:`score_values` (the controller's scores as one number an action, failing actions
   strongly negative), played by its argmax.
4. **Export** it as a ``hopper.mlp/3`` file (docs/schemas.md), which the core plays in Rust:
   ``hopper simulate --policy student.json``, the Gymnasium env, the benchmark.

Every round's dataset is saved in the ``data`` folder (``round-N.npz``, schema
``hopper.dagger-data/3``: the observations, states, labels, the controller's scores of every
action, actions played, the episodes' starts and outcomes, and ``meta``, a JSON text of the
settings, the round and a SHA-256 digest of every array; ``/2`` files, with ``episode_steps`` for
``episode_cycles``, and ``/1`` files, without the scores, are still read) with the student of
that round (``student-round-N.json``; round 0's is the behaviour-cloning student). Run again
with the same settings, it reuses every round already there after checking its digests (a
damaged file is refused naming the field) and its settings (another run's folder is refused
naming the setting); ``force`` recomputes them. The same seed gives the same
datasets and the same student, byte for byte.

``blind=True`` trains a student that sees no ground ahead (``ahead_m = []``); ``history=k`` one
whose input goes on with the last k cycles' start states and the frequencies played, whoever
played them (``hopper_core::observe::History``; the file's ``history_cycles``). ``robots`` is the
hook for a robot distribution: a function of ``(round, episode)`` returning ``(plant, model)``,
the robot simulated and the robot the expert plans on; by default both are ``robot``.
``robot_distribution`` (a :class:`hopper.RobotDistribution` or its TOML file) fills it in:
rollout ``e`` of round ``r`` plays on robot ``r·100,000 + e`` of ``seed``, drawn around
``robot``, and the expert plans on that plant (``teacher="plant"``: a privileged teacher, as in
teacher-student locomotion work) or on ``robot`` (``teacher="nominal"``); the student sees only
its observation either way.

``target="shielded"`` fine-tunes a student file (``init``, e.g. a PPO export) instead of training
from scratch: every round rolls out the current student with the controller as its shield
(β = 0): at each cycle the controller judges the student's action by its whole lookahead
(``ModelPredictive::survives``), and where no branch under it survives, it plays the least change
that has one (the nearest frequency that does; its own choice where none does). The states are
labelled with what was played (``played``; ``shielded`` says where the shield acted), and the
file's network, inputs and standardisation kept, is trained further on all rounds' states
(:func:`fine_tune`). Needs scikit-learn (the ``dagger`` extra).
"""

from __future__ import annotations

import argparse
import hashlib
import io
import json
import math
import os
import sys
import time
import warnings
import zipfile
from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np

from . import _args, _hopper, benchmark_protocol
from ._hopper import Robot, RobotDistribution, Terrain

MLP_SCHEMA = "hopper.mlp/3"
"""Schema tag of the student files it writes (``hopper_core::policy::mlp``)."""

MLP_SCHEMA_V2 = "hopper.mlp/2"
"""The student tag before the cycles' keys (``max_steps``, ``replay.steps``): still read (and
replaced in place)."""

MLP_SCHEMA_V1 = "hopper.mlp/1"
"""The first student tag: still read (and replaced in place)."""

MLP_SCHEMAS = (MLP_SCHEMA, MLP_SCHEMA_V2, MLP_SCHEMA_V1)
"""Every student tag: a file of any of them is replaced in place."""

DATA_SCHEMA = "hopper.dagger-data/3"
"""Schema tag of a round's dataset (the ``schema`` of its ``meta``)."""

DATA_SCHEMA_2 = "hopper.dagger-data/2"
"""The dataset schema before the rollouts' leg cycles were named so (``episode_steps``): still
read, the array returned under its current name."""

DATA_SCHEMA_1 = "hopper.dagger-data/1"
"""The first dataset schema, without the controller's scores: still read (``target="action"``)."""

TARGETS = ("action", "scores", "shielded")
"""What a student is trained on: the controller's action (a classifier), its scores of every
action (a regressor, :func:`score_values`), or, for a student fine-tuned from a file (``init``),
what its shielded rollouts played: its own action where the controller's whole lookahead
finds a way on after it, else the nearest that has one (a classifier started from the file's
weights)."""

DEFAULT_AHEAD_M = (0.1, 0.2, 0.3, 0.4, 0.5)
"""The look-ahead points of the env's default observation, m."""

NEVER = -sys.float_info.max
"""The bias of an action the classifier never saw: its logit never wins the argmax."""

# The arrays of a round's dataset, in digest order: per cycle, then per episode.
_CYCLE_FIELDS = ("observations", "states", "labels", "played", "episode", "cycle")
_EPISODE_FIELDS = ("episode_terrain_seed", "episode_y0", "episode_xdot0", "episode_cycles", "episode_distance")
# Per labelled state and action (schema 2 on).
_SCORE_FIELDS = ("score_cycles", "score_next", "score_progress_m")
_FIELDS = _CYCLE_FIELDS + _EPISODE_FIELDS + _SCORE_FIELDS
# Arrays a dataset holds only where its rounds had them (listed in its meta's digests, then
# checked as the others): per cycle, whether the shield played another action than the student's.
_OPTIONAL_FIELDS = ("shielded",)
# The arrays renamed in schema 3, by their current name: their name in the older schemas.
_OLD_NAMES = {"episode_cycles": "episode_steps"}
_FIELDS_2 = tuple(_OLD_NAMES.get(f, f) for f in _FIELDS)
_FIELDS_1 = tuple(_OLD_NAMES.get(f, f) for f in _CYCLE_FIELDS + _EPISODE_FIELDS)
# The arrays of each schema, by its tag, as stored.
_SCHEMA_FIELDS = {DATA_SCHEMA: _FIELDS, DATA_SCHEMA_2: _FIELDS_2, DATA_SCHEMA_1: _FIELDS_1}

RobotsFn = Callable[[int, int], "tuple[Robot, Robot]"]

TEACHERS = ("plant", "nominal")
"""What the expert plans on under a ``robot_distribution``: the rollout's own robot (a
privileged teacher) or the nominal one."""

_ROBOTS_PER_ROUND = 100_000
"""Robot indices a round spans (the most ``episodes`` a round takes)."""

# Settings added after the first datasets were written, and the value those ran with.
_ADDED_SETTINGS = {"target": "action", "robot_distribution": None, "teacher": None, "history_cycles": 0,
                   "init": None}


def _sha256(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def _array_digest(a: np.ndarray) -> str:
    """SHA-256 over an array's dtype, shape and bytes (C order)."""
    head = f"{a.dtype.str}|{list(a.shape)}|".encode()
    return _sha256(head + np.require(a, requirements="C").tobytes())


def _canonical(obj: Any) -> str:
    return json.dumps(obj, sort_keys=True, separators=(",", ":"))


def _npz_bytes(arrays: dict[str, np.ndarray]) -> bytes:
    """An ``.npz`` archive of ``arrays`` with fixed timestamps, so equal arrays give equal bytes."""
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", compression=zipfile.ZIP_DEFLATED) as z:
        for name, a in arrays.items():
            member = io.BytesIO()
            np.lib.format.write_array(member, np.require(a, requirements="C"), allow_pickle=False)
            info = zipfile.ZipInfo(f"{name}.npy", date_time=(1980, 1, 1, 0, 0, 0))
            info.compress_type = zipfile.ZIP_DEFLATED
            info.external_attr = 0o644 << 16
            z.writestr(info, member.getvalue())
    return buf.getvalue()


def save_round(path: str | os.PathLike[str], arrays: dict[str, np.ndarray], meta: dict[str, Any],
               force: bool = False) -> str:
    """Writes one round's dataset: ``arrays`` (every name of the schema) and ``meta``, with a
    digest of each array in ``meta["digests"]`` and one of ``meta`` itself in ``meta_digest``,
    which it returns. Atomic and locked; a file of another kind is refused unless ``force``."""
    missing = [f for f in _FIELDS if f not in arrays]
    if missing:
        raise ValueError(f"dataset: missing arrays {missing}")
    fields = _FIELDS + tuple(f for f in _OPTIONAL_FIELDS if f in arrays)
    meta = dict(meta, schema=DATA_SCHEMA, digests={f: _array_digest(arrays[f]) for f in fields})
    text = _canonical(meta)
    p = Path(path)
    if not force and p.exists() and p.stat().st_size > 0:
        try:
            load_round(p)
        except ValueError as e:
            if "schema" in str(e) or "not a" in str(e):
                raise OSError(f"{p}: {e}; give another folder, or --force to replace it") from None
    out = {f: arrays[f] for f in fields}
    out["meta"] = np.array(text)
    out["meta_digest"] = np.array(_sha256(text.encode()))
    _hopper.write_output(os.fspath(p), _npz_bytes(out))
    return str(out["meta_digest"][()])


def load_round(path: str | os.PathLike[str]) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
    """Reads a round's dataset and checks it: ValueError naming the field whose digest fails
    (``labels``, ``meta``), or saying what the file is when it is not a dataset. A
    ``hopper.dagger-data/2`` file is read the same, its ``episode_steps`` returned as
    ``episode_cycles``; a ``/1`` file too, without the ``score_*`` arrays."""
    p = Path(path)
    try:
        z = np.load(p, allow_pickle=False)
    except (OSError, ValueError, zipfile.BadZipFile) as e:
        raise ValueError(f"{p}: not a {DATA_SCHEMA} dataset ({e})") from None
    with z:
        names = set(z.files)
        if "meta" not in names or "meta_digest" not in names:
            raise ValueError(f"{p}: not a {DATA_SCHEMA} dataset (no meta)")
        text = str(z["meta"][()])
        if _sha256(text.encode()) != str(z["meta_digest"][()]):
            raise ValueError(f"{p}: meta: does not match its digest (the file was changed)")
        meta = json.loads(text)
        if meta.get("schema") not in _SCHEMA_FIELDS:
            raise ValueError(f"{p}: schema = {meta.get('schema')!r}: expected {DATA_SCHEMA} "
                             f"(or {DATA_SCHEMA_2}, {DATA_SCHEMA_1})")
        current = {old: new for new, old in _OLD_NAMES.items()} if meta["schema"] != DATA_SCHEMA else {}
        arrays = {}
        optional = [f for f in _OPTIONAL_FIELDS if f in meta.get("digests", {})]
        for f in (*_SCHEMA_FIELDS[meta["schema"]], *optional):
            if f not in names:
                raise ValueError(f"{p}: {f}: missing")
            a = z[f]
            if _array_digest(a) != meta["digests"].get(f):
                raise ValueError(f"{p}: {f}: does not match its digest (the file was changed)")
            arrays[current.get(f, f)] = a
    return arrays, meta


def export(clf: Any, mean: np.ndarray, scale: np.ndarray, ahead_m: Sequence[float],
           actions_hz: Sequence[float], history_cycles: int = 0) -> dict[str, Any]:
    """The ``policy`` of a ``hopper.mlp/3`` file (its input: the observation at ``ahead_m``, then
    ``history_cycles`` past cycles) from a fitted ``MLPClassifier`` whose classes
    are action indices, or an ``MLPRegressor`` with one output per action: each ``coefs_``
    matrix transposed (the file is one row per output unit). For a classifier, an action it
    never saw gets zero weights and the bias :data:`NEVER`; with two classes (scikit-learn's
    single logistic unit ``z``) the first class gets the logit 0 and the second ``z``, so the
    argmax is scikit-learn's ``predict``. A regressor's outputs are the file's, so the core plays
    the argmax of its ``predict``."""
    kind = getattr(clf, "out_activation_", None)
    if kind not in ("softmax", "logistic", "identity"):
        raise ValueError("export: expected a fitted MLPClassifier or MLPRegressor")
    if clf.activation != "relu":
        raise ValueError(f"activation = {clf.activation!r}: the core plays relu networks")
    layers = [{"weights": w.T.tolist(), "biases": b.tolist()} for w, b in zip(clf.coefs_[:-1], clf.intercepts_[:-1])]
    w, b = clf.coefs_[-1], clf.intercepts_[-1]
    if kind == "identity":
        if w.shape[1] != len(actions_hz):
            raise ValueError(f"export: the regressor has {w.shape[1]} outputs, needs one per action: {len(actions_hz)}")
        layers.append({"weights": w.T.tolist(), "biases": b.tolist()})
        return _policy(layers, mean, scale, ahead_m, actions_hz, history_cycles)
    classes = [int(c) for c in clf.classes_]
    if any(not 0 <= c < len(actions_hz) for c in classes):
        raise ValueError(f"classes_ = {classes}: must be action indices below {len(actions_hz)}")
    hidden = w.shape[0]
    rows = [[0.0] * hidden for _ in actions_hz]
    biases = [NEVER] * len(actions_hz)
    if w.shape[1] == 1:
        c0, c1 = classes
        biases[c0] = 0.0
        rows[c1], biases[c1] = w[:, 0].tolist(), float(b[0])
    else:
        for j, c in enumerate(classes):
            rows[c], biases[c] = w[:, j].tolist(), float(b[j])
    layers.append({"weights": rows, "biases": biases})
    return _policy(layers, mean, scale, ahead_m, actions_hz, history_cycles)


def _policy(layers: list[dict[str, Any]], mean: np.ndarray, scale: np.ndarray, ahead_m: Sequence[float],
            actions_hz: Sequence[float], history_cycles: int) -> dict[str, Any]:
    # history_cycles is left out where 0, as the core writes it, so older students keep their bytes.
    return {
        "ahead_m": [float(d) for d in ahead_m],
        **({"history_cycles": history_cycles} if history_cycles else {}),
        "input_mean": [float(v) for v in mean],
        "input_scale": [float(v) for v in scale],
        "hidden_activation": "relu",
        "layers": layers,
        "actions_hz": [float(a) for a in actions_hz],
    }


def score_values(cycles: np.ndarray, nxt: np.ndarray, progress_m: np.ndarray, labels: np.ndarray,
                 depth: int, progress_weight: float = 0.1) -> np.ndarray:
    """The controller's scores of every action (n × actions: ``score_cycles``, ``score_next``,
    ``score_progress_m`` of a dataset) as one value an action, the regression target of
    ``target="scores"``: −1 where the action's first cycle fails; 0 where it survives it but
    no branch under it was scored (it did not last depth − 1 cycles, or the search did not
    expand it); 0.25 where a branch under it was scored but no action survived the cycle after
    it; 0.75 + 0.25 · (actions surviving the cycle after its best branch) / actions where one
    did (it survived the whole lookahead). Every surviving action loses ``progress_weight`` ·
    min(1, shortfall / 0.1 m), its predicted progress's shortfall behind the controller's choice
    (``labels``), so the choice has the largest value of its state (ties aside)."""
    cycles, nxt = np.asarray(cycles), np.asarray(nxt)
    n = cycles.shape[1]
    scored = cycles >= max(depth - 1, 1)
    v = np.where(cycles == 0, -1.0, np.where(scored, np.where(nxt > 0, 0.75 + 0.25 * nxt / n, 0.25), 0.0))
    progress = np.asarray(progress_m, dtype=float)
    chosen = progress[np.arange(len(progress)), np.asarray(labels)][:, None]
    with np.errstate(invalid="ignore"):
        shortfall = np.clip((chosen - progress) / 0.1, 0.0, 1.0)
    alive = cycles > 0
    v[alive] -= progress_weight * np.nan_to_num(shortfall, nan=1.0)[alive]
    return v


def student_actions(model: Any, x: np.ndarray) -> np.ndarray:
    """The action indices a fitted student (:func:`fit`'s model, with its ``input_mean`` and
    ``input_scale``) plays at raw observations ``x``: the classifier's ``predict``, or the
    argmax of the regressor's outputs (ties to the lower index, as the core plays it)."""
    z = (np.asarray(x) - model.input_mean) / model.input_scale
    clip = getattr(model, "input_clip", None)
    if clip is not None:
        z = np.clip(z, -clip, clip)
    if getattr(model, "out_activation_", None) == "identity":
        return np.argmax(model.predict(z), axis=1)
    return np.asarray(model.predict(z))


def fit(
    x: np.ndarray, y: np.ndarray, hidden: Sequence[int], seed: int, max_iter: int
) -> tuple[Any, np.ndarray, np.ndarray]:
    """Standardises ``x`` (mean, standard deviation; 1 where it is 0) and fits, on one BLAS
    thread with ``random_state`` = ``seed``, an ``MLPClassifier`` on the action indices ``y``
    (one dimension) or an ``MLPRegressor`` on the values ``y`` (n × actions,
    :func:`score_values`). Returns it (with ``input_mean`` and ``input_scale`` set), the mean
    and the scale. ValueError when the labels hold a single action."""
    try:
        from sklearn.exceptions import ConvergenceWarning
        from sklearn.neural_network import MLPClassifier, MLPRegressor
        from threadpoolctl import threadpool_limits
    except ImportError as e:
        raise ImportError(f"hopper.dagger needs scikit-learn: pip install \"hopper-sim[dagger]\" ({e})") from None
    if y.ndim == 1 and len(np.unique(y)) < 2:
        raise ValueError(f"labels: the expert chose one action only ({int(y[0])}) in {len(y)} states; roll out more")
    mean = x.mean(axis=0)
    scale = x.std(axis=0)
    scale[~(scale > 1e-12)] = 1.0
    kind = MLPClassifier if y.ndim == 1 else MLPRegressor
    clf = kind(hidden_layer_sizes=tuple(hidden), activation="relu", random_state=seed, max_iter=max_iter)
    with threadpool_limits(1), warnings.catch_warnings():
        warnings.simplefilter("ignore", ConvergenceWarning)
        clf.fit((x - mean) / scale, y)
    clf.input_mean, clf.input_scale = mean, scale
    return clf, mean, scale


def fine_tune(policy: dict[str, Any], x: np.ndarray, y: np.ndarray, seed: int, epochs: int,
              learning_rate: float, weight: np.ndarray | None = None) -> tuple[Any, dict[str, Any]]:
    """Student ``policy`` (a ``hopper.mlp`` file's ``policy``) trained further on the action
    indices ``y`` at raw observations ``x``: a scikit-learn ``MLPClassifier`` with one class per
    action, started from the file's weights (its logits are the file's last layer), its inputs
    standardised (and clipped) as the file does, ``epochs`` passes of Adam at ``learning_rate`` in
    batches of 200, ``random_state`` = ``seed``, one BLAS thread, each state's loss weighted by
    ``weight`` (None: all 1). Returns the classifier (with
    ``input_mean``, ``input_scale`` and ``input_clip`` set, for :func:`student_actions`) and the
    new ``policy``: the file's with its layers replaced. ValueError for a file it cannot start
    from."""
    try:
        from sklearn.neural_network import MLPClassifier
        from threadpoolctl import threadpool_limits
    except ImportError as e:
        raise ImportError(f"hopper.dagger needs scikit-learn: pip install \"hopper-sim[dagger]\" ({e})") from None
    layers, n = policy["layers"], len(policy["actions_hz"])
    if n < 3 or len(layers[-1]["biases"]) != n:
        raise ValueError(f"init: layers[-1] has {len(layers[-1]['biases'])} outputs for {n} actions: "
                         "needs one logit per action, at least 3")
    mean, scale = np.asarray(policy["input_mean"], float), np.asarray(policy["input_scale"], float)
    clip = policy.get("input_clip")
    z = (np.asarray(x, float) - mean) / scale
    if clip is not None:
        z = np.clip(z, -clip, clip)
    clf = MLPClassifier(hidden_layer_sizes=tuple(len(layer["biases"]) for layer in layers[:-1]),
                        activation=policy["hidden_activation"], learning_rate_init=learning_rate,
                        batch_size=min(200, len(z)), random_state=seed)
    with threadpool_limits(1):
        # One step builds the layers; the file's weights then replace them, with a fresh Adam.
        clf.set_params(batch_size=1)
        clf.partial_fit(z[:1], y[:1], classes=np.arange(n))
        clf.set_params(batch_size=min(200, len(z)))
        clf.coefs_ = [np.array(layer["weights"], float).T.copy() for layer in layers]
        clf.intercepts_ = [np.array(layer["biases"], float) for layer in layers]
        del clf._optimizer
        for _ in range(epochs):
            clf.partial_fit(z, y, sample_weight=weight)
    clf.input_mean, clf.input_scale, clf.input_clip = mean, scale, clip
    tuned = dict(policy, layers=[{"weights": w.T.tolist(), "biases": b.tolist()}
                                 for w, b in zip(clf.coefs_, clf.intercepts_)])
    return clf, tuned


def _init_policy(init: str | os.PathLike[str], actions_hz: Sequence[float]) -> dict[str, Any]:
    """The ``policy`` of network file ``init``, checked by the core; ValueError naming what is wrong."""
    text = Path(init).read_text(encoding="utf-8")
    _hopper.policy_info(text)  # the core's checks, naming the field
    policy = json.loads(text).get("policy")
    if not isinstance(policy, dict) or "layers" not in policy:
        raise ValueError(f"init = {os.fspath(init)!r}: not a network file (hopper.mlp)")
    if [float(a) for a in policy["actions_hz"]] != [float(a) for a in actions_hz]:
        raise ValueError(f"init: policy.actions_hz = {policy['actions_hz']}: must be the expert's {list(actions_hz)}")
    return policy


def _check_int(name: str, v: Any, lo: int, hi: int) -> int:
    if isinstance(v, bool) or not isinstance(v, (int, np.integer)):
        raise TypeError(f"{name}: expected an int, got {type(v).__name__}")
    if not lo <= v <= hi:
        raise ValueError(f"{name} = {v}: must be in {lo}..={hi}")
    return int(v)


def _check_float(name: str, v: Any, ok: Callable[[float], bool], why: str) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float, np.integer, np.floating)):
        raise TypeError(f"{name}: expected a number, got {type(v).__name__}")
    v = float(v)
    if not (math.isfinite(v) and ok(v)):
        raise ValueError(f"{name} = {v}: {why}")
    return v


def _plan(
    rnd: int, episodes: int, seed: int, train_seeds: list[int], flat_share: float
) -> list[tuple[int, float, float]]:
    """Round ``rnd``'s rollouts: (terrain seed or −1 for flat, y0, xdot0), drawn from a numpy
    PCG64 stream seeded by (seed, round)."""
    rng = np.random.Generator(np.random.PCG64([seed, rnd]))
    out = []
    for _ in range(episodes):
        flat = rng.random() < flat_share
        t = -1 if flat else int(train_seeds[int(rng.integers(len(train_seeds)))])
        y0 = round(float(rng.uniform(0.02, 0.05)), 4)
        xdot0 = round(float(rng.uniform(0.0, 0.2)), 4)
        out.append((t, y0, xdot0))
    return out


def _mlp_doc(policy: dict[str, Any], robot: Robot, protocol: dict[str, Any], training: dict[str, Any],
             replay: dict[str, Any]) -> dict[str, Any]:
    from . import __version__

    return {
        "schema": MLP_SCHEMA,
        "version": __version__,
        "robot": json.loads(robot.to_json()),
        "terrain": json.loads(protocol["train_terrains"][0].to_json()),
        "start": dict(protocol["start"]),
        "max_cycles": protocol["max_cycles"],
        "policy": policy,
        "training": training,
        "replay": replay,
    }


def _doc_text(doc: dict[str, Any]) -> str:
    return json.dumps(doc, separators=(",", ":")) + "\n"


def dagger(
    out: str | os.PathLike[str],
    rounds: int = 5,
    episodes: int = 100,
    blind: bool = False,
    ahead_m: Sequence[float] | None = None,
    seed: int = 0,
    beta_decay: float = 0.5,
    expert_rtol: float | None = 1e-4,
    mpc_settings: str | None = None,
    train_seeds: tuple[int, int] = (0, 99),
    max_height_m: float = 0.05,
    max_cycles: int = 50,
    flat_share: float = 0.25,
    hidden: Sequence[int] = (64, 64),
    max_iter: int = 200,
    target: str = "action",
    progress_weight: float = 0.1,
    data: str | os.PathLike[str] | None = None,
    force: bool = False,
    jobs: int | None = None,
    robot: Robot | None = None,
    robots: RobotsFn | None = None,
    robot_distribution: RobotDistribution | str | os.PathLike[str] | None = None,
    teacher: str = "plant",
    history: int = 0,
    init: str | os.PathLike[str] | None = None,
    learning_rate: float = 1e-4,
    progress: bool = True,
) -> dict[str, Any]:
    """Trains a student by DAgger (the module's doc) and writes it to ``out`` (``hopper.mlp/3``).

    ``rounds`` rounds (round 0: behaviour cloning) of ``episodes`` rollouts each, at most
    ``max_cycles`` cycles; ``ahead_m`` the look-ahead points (default 0.1–0.5 m; ``blind``: none);
    ``expert_rtol`` the controller's lookahead tolerance (None: the robot's own) and
    ``mpc_settings`` more of its TOML settings (``depth = 2``); ``target`` what the student
    learns (:data:`TARGETS`; ``progress_weight`` is :func:`score_values`'s); ``target="shielded"``
    needs ``init``, the student file to start from (its inputs, ``ahead_m`` and ``history``, and
    its network's shape are kept): every round rolls out the current student (round 0: ``init``)
    with the controller as its shield (β = 0; the controller plays only where the student's
    action has no way on through its whole lookahead), labels each state with the action played,
    and fine-tunes ``init`` on all rounds' states (:func:`fine_tune`, ``max_iter`` passes at
    ``learning_rate``); ``data`` the folder of the
    rounds' datasets (default: ``out`` without ``.json``, plus ``.dagger``). Returns a dict of
    ``rounds`` (per round: ``round``, ``beta``, ``episodes``, ``labels``, ``mean_steps``,
    ``mean_distance`` of the rollouts, ``labels_per_s`` (None when reused), ``student``: its
    file), ``labelled_states``, ``out``, ``doc`` (the file as a dict) and ``classifier`` (the
    fitted ``MLPClassifier`` or ``MLPRegressor``, with ``input_mean`` and ``input_scale``;
    :func:`student_actions` plays it).
    ValueError naming the argument for a bad one; OSError for a file it may not replace.
    """
    rounds = _check_int("rounds", rounds, 1, 10)
    history = _check_int("history", history, 0, 8)
    episodes = _check_int("episodes", episodes, 1, 100_000)
    seed = _check_int("seed", seed, 0, 2**32 - 1)
    max_cycles = _check_int("max_cycles", max_cycles, 1, 100_000)
    max_iter = _check_int("max_iter", max_iter, 1, 100_000)
    beta_decay = _check_float("beta_decay", beta_decay, lambda v: 0 <= v <= 1, "must be in [0, 1]")
    flat_share = _check_float("flat_share", flat_share, lambda v: 0 <= v <= 1, "must be in [0, 1]")
    if expert_rtol is not None:
        expert_rtol = _check_float("expert_rtol", expert_rtol, lambda v: 0 < v < 1, "must be in (0, 1)")
    hidden = [_check_int(f"hidden[{i}]", h, 1, 4096) for i, h in enumerate(hidden)]
    if target not in TARGETS:
        raise ValueError(f"target = {target!r}: must be one of {', '.join(TARGETS)}")
    progress_weight = _check_float("progress_weight", progress_weight, lambda v: 0 <= v <= 0.25, "must be in [0, 0.25]")
    if not hidden:
        raise ValueError("hidden = []: needs at least one hidden layer")
    shielded = target == "shielded"
    if shielded and init is None:
        raise ValueError("init = None: target = 'shielded' needs a student file to start from")
    if init is not None and not shielded:
        raise ValueError(f"init = {os.fspath(init)!r}: only target = 'shielded' starts from a file")
    learning_rate = _check_float("learning_rate", learning_rate, lambda v: 0 < v <= 1, "must be in (0, 1]")
    if blind:
        if ahead_m:
            raise ValueError(f"ahead_m = {list(ahead_m)}: a blind student sees no ground ahead")
        ahead = []
    else:
        ahead = [float(d) for d in (DEFAULT_AHEAD_M if ahead_m is None else ahead_m)]
    if robots is not None and not callable(robots):
        raise TypeError("robots: expected a function of (round, episode) returning (plant, model)")
    if teacher not in TEACHERS:
        raise ValueError(f"teacher = {teacher!r}: must be one of {', '.join(TEACHERS)}")
    robot = robot if robot is not None else Robot()
    dist_digest = None
    if robot_distribution is not None:
        if robots is not None:
            raise ValueError("robot_distribution: give it or robots, not both")
        dist = _distribution(robot_distribution, robot)
        dist_digest = _sha256(dist.to_json().encode())
        robots = _distribution_robots(dist, seed, robot, teacher)
    out = Path(out)
    _check_out(out, force)
    data_dir = Path(data) if data is not None else out.with_name(out.stem + ".dagger")
    protocol = benchmark_protocol(train_seeds=train_seeds, max_height_m=max_height_m, max_cycles=max_cycles)
    settings_toml = "" if expert_rtol is None else f"rtol = {expert_rtol!r}\n"
    settings_toml += mpc_settings or ""
    expert = _hopper.ModelPredictive(robot, Terrain.flat(), settings_toml or None)
    actions_hz, depth = expert.actions_hz, expert.depth
    init_policy = None
    if init is not None:
        init_policy = _init_policy(init, actions_hz)
        file_ahead = [float(d) for d in init_policy["ahead_m"]]
        file_history = int(init_policy.get("history_cycles", 0))
        if (blind or ahead_m is not None) and ahead != file_ahead:
            raise ValueError(f"ahead_m = {ahead}: the init file reads {file_ahead}")
        if history not in (0, file_history):
            raise ValueError(f"history = {history}: the init file reads {file_history} past cycles")
        ahead, history = file_ahead, file_history
        hidden = [len(layer["biases"]) for layer in init_policy["layers"][:-1]]
    terrains = [Terrain.flat(), *protocol["train_terrains"]]
    index_of = {s: i + 1 for i, s in enumerate(protocol["train_seeds"])}
    settings = {
        "trainer": "hopper.dagger",
        "episodes_per_round": episodes,
        "seed": seed,
        "beta_decay": beta_decay,
        "expert_settings": settings_toml,
        "expert_rtol": expert_rtol,
        "train_seeds": list(protocol["protocol"]["train_seeds"]),
        "max_height_m": protocol["max_height_m"],
        "max_cycles": max_cycles,
        "flat_share": flat_share,
        "ahead_m": ahead,
        "history_cycles": history,
        "hidden_layer_sizes": hidden,
        "max_iter": max_iter,
        "target": target,
        "robot": _sha256(robot.to_json().encode()),
        "robot_distribution": dist_digest,
        "teacher": teacher if dist_digest is not None else None,
        "robots": "per episode (meta.robots)" if robots is not None else "robot",
        "starts": "y0 ~ U[0.02, 0.05] m, xdot0 ~ U[0, 0.2] m/s, rounded to 0.1 mm and 0.1 mm/s",
    }
    if target == "scores":
        settings["progress_weight"] = progress_weight
    if init_policy is not None:
        settings["init"] = _sha256(json.dumps(init_policy, separators=(",", ":")).encode())
        settings["learning_rate"] = learning_rate
        settings["hidden_activation"] = init_policy["hidden_activation"]
    data_dir.mkdir(parents=True, exist_ok=True)
    xs: list[np.ndarray] = []
    ys: list[np.ndarray] = []
    student_text: str | None = None
    student: dict[str, Any] | None = None
    report: list[dict[str, Any]] = []
    digests: list[str] = []
    clf = mean = scale = None
    if init_policy is not None:
        student_text = json.dumps(init_policy, separators=(",", ":"))
    for rnd in range(rounds):
        beta = 0.0 if shielded else 1.0 if rnd == 0 else beta_decay**rnd
        plan = _plan(rnd, episodes, seed, protocol["train_seeds"], flat_share)
        if robots is None:
            pool, pairs = [robot], [(0, 0)] * episodes
            robot_meta: list[list[str]] | None = None
        else:
            pool, pairs, robot_meta = [], [], []
            for e in range(episodes):
                plant, model = robots(rnd, e)
                if not isinstance(plant, Robot) or not isinstance(model, Robot):
                    raise TypeError(f"robots({rnd}, {e}): expected (Robot, Robot)")
                pairs.append((len(pool), len(pool) + 1))
                pool += [plant, model]
                robot_meta.append([plant.to_json(), model.to_json()])
        student_digest = None if student_text is None else _sha256(student_text.encode())
        meta_want = {"round": rnd, "beta": beta, "settings": settings, "student": student_digest, "robots": robot_meta}
        path = data_dir / f"round-{rnd}.npz"
        arrays = None
        if path.exists() and path.stat().st_size > 0 and not force:
            try:
                arrays, meta = load_round(path)
            except ValueError as e:
                raise ValueError(f"{e}; --force recomputes the round") from None
            if target == "scores" and meta["schema"] == DATA_SCHEMA_1:
                raise ValueError(f"{path}: schema = {meta['schema']!r} holds no scores for target = 'scores': "
                                 "--force recomputes the round, or train with --target action")
            for key in ("round", "beta", "settings", "student", "robots"):
                if key == "settings":
                    for k, v in settings.items():
                        # A folder written before a setting existed ran with its default.
                        have = meta["settings"].get(k, _ADDED_SETTINGS.get(k))
                        if have != v:
                            raise ValueError(
                                f"{path}: settings.{k} = {have!r}, this run asks {v!r}: "
                                "give another --data folder, or --force to recompute"
                            )
                elif meta.get(key) != meta_want[key]:
                    raise ValueError(f"{path}: {key} = {meta.get(key)!r}, this run expects {meta_want[key]!r}: "
                                     "give another --data folder, or --force to recompute")
            rate = None
            work = meta["work"]
            digest = _sha256(_canonical(meta).encode())
        if arrays is None:
            t0 = time.perf_counter()
            r = _hopper.dagger_rollouts(
                pool,
                terrains,
                [(0 if t < 0 else index_of[t], y0, x0, p, m) for (t, y0, x0), (p, m) in zip(plan, pairs)],
                student=student_text,
                beta=beta,
                expert=True,
                settings=settings_toml or None,
                seed=seed + 1_000_003 * rnd,
                max_cycles=max_cycles,
                ahead_m=ahead,
                history_cycles=history,
                shield=shielded,
                jobs=jobs,
                progress=f"dagger round {rnd}" if progress else None,
            )
            secs = time.perf_counter() - t0
            arrays = {
                "observations": r["observations"],
                "states": r["states"],
                "labels": r["labels"],
                "played": r["played"],
                "episode": r["episode"],
                "cycle": r["cycle"],
                "episode_terrain_seed": np.array([t for t, _, _ in plan], dtype=np.int64),
                "episode_y0": np.array([y for _, y, _ in plan]),
                "episode_xdot0": np.array([x for _, _, x in plan]),
                "episode_cycles": r["cycles"],
                "episode_distance": r["distance"],
                **{f: r[f] for f in _SCORE_FIELDS},
                **({"shielded": r["shielded"]} if shielded else {}),
            }
            work = dict(r["work"])
            digest = save_round(path, arrays, dict(meta_want, work=work), force=force)
            rate = len(arrays["labels"]) / secs if secs > 0 else None
        digests.append(digest)
        xs.append(arrays["observations"])
        if target == "scores":
            ys.append(score_values(arrays["score_cycles"], arrays["score_next"], arrays["score_progress_m"],
                                   arrays["labels"], depth, progress_weight))
        elif shielded:
            ys.append(arrays["played"])
        else:
            ys.append(arrays["labels"])
        x, y = np.concatenate(xs), np.concatenate(ys)
        student_path = data_dir / f"student-round-{rnd}.json"
        saved = None if rate is not None or force or rnd + 1 == rounds else _saved_student(data_dir, rnd, len(y))
        if saved is not None:
            doc, student_text = saved
        else:
            if init_policy is not None:
                clf, student = fine_tune(init_policy, x, y, seed, max_iter, learning_rate)
            else:
                clf, mean, scale = fit(x, y, hidden, seed, max_iter)
                student = export(clf, mean, scale, ahead, actions_hz, history)
            replay = _replay(student, robot, protocol)
            iterations = int(clf.n_iter_) if init_policy is None else max_iter
            fitted = dict(settings, round_digests=list(digests), iterations=iterations)
            if target != "scores":
                fitted["classes"] = [int(c) for c in clf.classes_]
            training = {
                "library": f"scikit-learn {_sklearn_version()} {type(clf).__name__}",
                "settings": fitted,
                "labelled_states": int(len(y)),
                "rounds": rnd + 1,
            }
            doc = _mlp_doc(student, robot, protocol, training, replay)
            student_text = json.dumps(student, separators=(",", ":"))
            _hopper.write_output(os.fspath(student_path), _doc_text(doc).encode(), list(MLP_SCHEMAS), force)
        row = {
            "round": rnd,
            "beta": beta,
            "episodes": episodes,
            "labels": int(len(arrays["labels"])),
            "mean_steps": float(np.mean(arrays["episode_cycles"])),
            "mean_distance": float(np.mean(arrays["episode_distance"])),
            "labels_per_s": rate,
            **({"shielded": int(np.sum(arrays["shielded"]))} if shielded else {}),
            "work": work,
            "student": os.fspath(student_path),
        }
        report.append(row)
        if progress:
            speed = "reused" if rate is None else f"{rate:.1f} labels/s"
            if shielded:
                speed += f", {row['shielded']} shielded"
            print(
                f"dagger round {rnd}: beta {beta:.3g}, {row['labels']} labels ({speed}), rollouts "
                f"{row['mean_steps']:.1f} steps / {row['mean_distance']:.2f} m mean; {len(y)} states in all",
                file=sys.stderr,
            )
    text = _doc_text(doc)
    _hopper.write_output(os.fspath(out), text.encode(), list(MLP_SCHEMAS), force)
    return {"rounds": report, "labelled_states": int(len(y)), "out": os.fspath(out), "doc": doc, "classifier": clf}


def _distribution(d: RobotDistribution | str | os.PathLike[str], robot: Robot) -> RobotDistribution:
    """``d`` as a distribution around ``robot``: a path is read (OSError naming it), a
    :class:`RobotDistribution` re-centred on ``robot`` at each draw."""
    if isinstance(d, RobotDistribution):
        return d
    if isinstance(d, (str, os.PathLike)):
        return RobotDistribution.from_toml(os.fspath(d), robot)
    raise TypeError(f"robot_distribution: expected a RobotDistribution or a TOML path, got {type(d).__name__}")


def _distribution_robots(dist: RobotDistribution, seed: int, robot: Robot, teacher: str) -> RobotsFn:
    """The ``robots`` hook of a distribution: round ``r``'s rollout ``e`` on robot
    ``r·100,000 + e`` of ``seed`` (a round has at most 100,000, so no two rollouts share one), the
    expert planning on it or on ``robot``."""

    def robots(rnd: int, e: int) -> tuple[Robot, Robot]:
        plant = dist.sample(seed, rnd * _ROBOTS_PER_ROUND + e, robot)
        return plant, plant if teacher == "plant" else robot

    return robots


def _saved_student(data_dir: Path, rnd: int, labelled: int) -> tuple[dict[str, Any], str] | None:
    """Round ``rnd``'s saved student, when the next round's dataset (checked) records that it
    rolled out with exactly that network: a resumed run then need not fit it again."""
    try:
        _, meta = load_round(data_dir / f"round-{rnd + 1}.npz")
        doc = json.loads((data_dir / f"student-round-{rnd}.json").read_text(encoding="utf-8"))
        text = json.dumps(doc["policy"], separators=(",", ":"))
    except (OSError, ValueError, KeyError, TypeError):
        return None
    if meta.get("student") != _sha256(text.encode()) or doc.get("training", {}).get("labelled_states") != labelled:
        return None
    return doc, text


def _check_out(path: Path, force: bool) -> None:
    """Refuses, before any work, an ``out`` holding something other than a ``hopper.mlp`` file."""
    if force or not path.exists() or (path.is_file() and path.stat().st_size == 0):
        return
    try:
        tag = json.loads(path.read_text(encoding="utf-8")).get("schema")
    except (OSError, ValueError, UnicodeDecodeError, AttributeError):
        tag = None
    if tag not in MLP_SCHEMAS:
        what = f"a {tag!r} document" if tag else "a file hopper.dagger did not write"
        raise OSError(f"{path}: holds {what}, and this writes a {MLP_SCHEMA} file: "
                      "give another file, or --force to replace it")


def _sklearn_version() -> str:
    import sklearn

    return str(sklearn.__version__)


def _replay(policy: dict[str, Any], robot: Robot, protocol: dict[str, Any]) -> dict[str, Any]:
    """The student played on training terrain 0 from the protocol's start (the file's replay)."""
    start = protocol["start"]
    r = _hopper.dagger_rollouts(
        [robot], [protocol["train_terrains"][0]], [(0, start["y0"], start["xdot0"], 0, 0)],
        student=json.dumps(policy), expert=False, max_cycles=protocol["max_cycles"], jobs=1,
    )
    return {"distance": float(r["distance"][0]), "cycles": int(r["cycles"][0]), "outcome": r["outcome"][0]}


def evaluate(
    policy: str | os.PathLike[str],
    test_seeds: tuple[int, int] = (1000, 1099),
    max_height_m: float = 0.05,
    max_cycles: int = 50,
    jobs: int | None = None,
    shield: bool = False,
) -> dict[str, Any]:
    """A ``hopper.mlp/3`` (or older) file played on the benchmark's test terrains (from its start) and
    perturbed starts (flat ground), on its own robot: per episode ``steps`` and ``distance``
    (m), and statistics (``median_steps``, ``mean_steps``, ``mean_distance``, ``n``) for the
    terrains up to 3 cm (``terrains_0_3cm``), per height bin of the benchmark (``bins``) and
    for the starts (``perturbed_starts``). With ``shield`` the controller (its defaults, rtol
    10⁻⁴, the whole terrain in view) shields it as in ``target="shielded"``'s rollouts, and
    ``shielded`` counts the cycles where it acted and ``cycles`` all of them: what the student
    would make if a few corrections were all it lacked (no student: it simulates)."""
    text = Path(policy).read_text(encoding="utf-8")
    robot = _hopper.policy_info(text)["robot"]  # the core's checks, naming the field
    doc = json.loads(text)
    protocol = benchmark_protocol(test_seeds=test_seeds, max_height_m=max_height_m, max_cycles=max_cycles)
    tests = protocol["test_terrains"]
    start = protocol["start"]
    eps = [(i, start["y0"], start["xdot0"], 0, 0) for i in range(len(tests))]
    eps += [(len(tests), y0, x0, 0, 0) for y0, x0 in protocol["starts"]]
    net = doc["policy"]
    shielding = dict(expert=True, beta=0.0, shield=True, settings="rtol = 0.0001\n", ahead_m=net["ahead_m"],
                     history_cycles=net.get("history_cycles", 0)) if shield else dict(expert=False)
    r = _hopper.dagger_rollouts([robot], [*tests, Terrain.flat()], eps, student=json.dumps(net),
                                max_cycles=max_cycles, jobs=jobs, **shielding)
    steps, dist = r["cycles"], r["distance"]
    n = len(tests)

    def stats(idx: Sequence[int]) -> dict[str, Any]:
        s, d = steps[list(idx)], dist[list(idx)]
        return {"n": len(idx), "median_steps": float(np.median(s)) if len(idx) else None,
                "mean_steps": float(np.mean(s)) if len(idx) else None,
                "mean_distance": float(np.mean(d)) if len(idx) else None}

    largest = [rec["largest_obstacle_m"] for rec in protocol["test_records"]]
    bins = {cm: stats([i for i in range(n) if lo <= largest[i] < hi]) for cm, lo, hi in protocol["height_bins"]}
    return {
        "policy": os.fspath(policy),
        "terrains": {"seeds": protocol["test_seeds"], "steps": steps[:n].tolist(), "distance": dist[:n].tolist()},
        "starts": {"starts": protocol["starts"], "steps": steps[n:].tolist(), "distance": dist[n:].tolist()},
        "terrains_0_3cm": bins["0–3"],
        "bins": bins,
        "perturbed_starts": stats(range(n, len(eps))),
        **({"shielded": int(r["shielded"].sum()), "cycles": len(r["shielded"])} if shield else {}),
    }


class _Parser(argparse.ArgumentParser):
    """argparse with bad flags said in one line (``error: --rounds = 0: must be in 1..=10``), exit 2."""

    def error(self, message: str) -> Any:  # type: ignore[override]
        self.exit(2, f"error: {message}\n")


def _parser() -> argparse.ArgumentParser:
    p = _Parser(
        prog="python -m hopper.dagger",
        description="Distil the model-predictive controller into a small network by DAgger (docs/generalization.md).",
    )
    p.add_argument("--out", help="the student's hopper.mlp/3 file (written atomically)")
    p.add_argument("--rounds", type=_args.int_in("--rounds", 1, 10), default=5,
                   help="DAgger rounds, round 0 = behaviour cloning (5)")
    p.add_argument("--episodes", type=_args.int_in("--episodes", 1, 100_000), default=100,
                   help="rollouts per round (100)")
    p.add_argument("--blind", action="store_true", help="no ground_ahead_* inputs")
    p.add_argument("--history", type=_args.int_in("--history", 0, 8), default=0,
                   help="past cycles in the student's input: their start states and the frequencies played (0)")
    p.add_argument("--ahead", type=str, default=None,
                   help="look-ahead points, m, comma-separated (0.1,0.2,0.3,0.4,0.5)")
    p.add_argument("--seed", type=_args.int_in("--seed", 0, 2**32 - 1), default=0)
    p.add_argument("--beta-decay", type=_args.finite("--beta-decay"), default=0.5, help="beta_i = DECAY^i (0.5)")
    p.add_argument("--expert-rtol", type=_args.finite("--expert-rtol", positive=True), default=1e-4,
                   help="the controller's lookahead tolerance (1e-4)")
    p.add_argument("--mpc", type=str, default=None,
                   help="a TOML file of more controller settings (as hopper simulate --mpc)")
    p.add_argument("--train-seeds", type=_args.seed_range("--train-seeds", 10_000), default=range(0, 100))
    p.add_argument("--max-height", type=_args.finite("--max-height", positive=True), default=0.05)
    p.add_argument("--max-cycles", type=_args.int_in("--max-cycles", 1, 100_000), default=50)
    p.add_argument("--flat-share", type=_args.finite("--flat-share"), default=0.25,
                   help="share of rollouts on flat ground (0.25)")
    p.add_argument("--hidden", type=str, default="64,64", help="hidden layer sizes (64,64)")
    p.add_argument("--max-iter", type=_args.int_in("--max-iter", 1, 100_000), default=200,
                   help="the network's max_iter (200)")
    p.add_argument("--target", choices=TARGETS, default="action",
                   help="train on the controller's action (a classifier), its scores of every action (a "
                        "regressor), or, with --init, what the student played under the controller's shield")
    p.add_argument("--progress-weight", type=_args.finite("--progress-weight"), default=0.1,
                   help="--target scores: the value lost by 10 cm of progress behind the controller's choice (0.1)")
    p.add_argument("--init", metavar="FILE", default=None,
                   help="--target shielded: the student file (hopper.mlp) to start from and fine-tune")
    p.add_argument("--learning-rate", type=_args.finite("--learning-rate", positive=True), default=1e-4,
                   help="--target shielded: Adam's learning rate (1e-4)")
    p.add_argument("--robot-distribution", metavar="D.toml", default=None,
                   help="roll out on robots drawn from this distribution (examples/robots/distribution.toml)")
    p.add_argument("--teacher", choices=TEACHERS, default=None,
                   help="with --robot-distribution: the expert plans on each rollout's robot (plant, the default) "
                        "or on the nominal one")
    p.add_argument("--data", type=str, default=None, help="folder of the rounds' datasets (OUT.dagger)")
    p.add_argument("--force", action="store_true", help="replace files of another kind, recompute rounds already there")
    p.add_argument("--jobs", type=_args.int_in("--jobs", 1, 256), default=None)
    p.add_argument("--evaluate", metavar="FILE", nargs="+",
                   help="instead: play these student files on the benchmark's test set")
    p.add_argument("--shield", action="store_true",
                   help="with --evaluate: the controller shields the student (it simulates; a diagnostic)")
    p.add_argument("--test-seeds", type=_args.seed_range("--test-seeds", 10_000), default=range(1000, 1100))
    return p


def _floats(flag: str, text: str) -> list[float]:
    try:
        return [float(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise ValueError(f"{flag} = {text!r}: expected numbers separated by commas") from None


def _main(argv: list[str] | None = None) -> int:
    a = _parser().parse_args(argv)
    if a.evaluate:
        for f in a.evaluate:
            res = evaluate(f, test_seeds=(a.test_seeds[0], a.test_seeds[-1]), max_height_m=a.max_height,
                           max_cycles=a.max_cycles, jobs=a.jobs, shield=a.shield)
            keys = ("policy", "terrains_0_3cm", "bins", "perturbed_starts", "shielded", "cycles")
            print(json.dumps({k: res[k] for k in keys if k in res}))
        return 0
    if a.out is None:
        raise ValueError("--out: needs the student's file (or --evaluate FILE)")
    if a.teacher is not None and a.robot_distribution is None:
        raise ValueError(f"--teacher = {a.teacher}: needs --robot-distribution")
    hidden = [int(v) for v in _floats("--hidden", a.hidden)]
    mpc = Path(a.mpc).read_text(encoding="utf-8") if a.mpc else None
    res = dagger(
        a.out, rounds=a.rounds, episodes=a.episodes, blind=a.blind,
        ahead_m=None if a.ahead is None else _floats("--ahead", a.ahead), seed=a.seed,
        beta_decay=a.beta_decay, expert_rtol=a.expert_rtol, mpc_settings=mpc,
        train_seeds=(a.train_seeds[0], a.train_seeds[-1]), max_height_m=a.max_height, max_cycles=a.max_cycles,
        flat_share=a.flat_share, hidden=hidden, max_iter=a.max_iter, target=a.target,
        progress_weight=a.progress_weight, data=a.data, force=a.force, jobs=a.jobs,
        robot_distribution=a.robot_distribution, teacher=a.teacher or "plant", history=a.history,
        init=a.init, learning_rate=a.learning_rate,
    )
    print(json.dumps({"out": res["out"], "labelled_states": res["labelled_states"],
                      "rounds": [{k: v for k, v in r.items() if k != "work"} for r in res["rounds"]]}))
    return 0


if __name__ == "__main__":
    sys.exit(_args.run(_main))
