"""The hand-written stub `hopper/_hopper.pyi` names what the compiled module holds, with the
same parameter names; and `hopper.__all__` lists only what exists."""

from __future__ import annotations

import ast
import inspect
from pathlib import Path
from typing import Union

import hopper
import pytest
from hopper import _hopper

STUB = Path(__file__).resolve().parents[2] / "crates" / "hopper-py" / "python" / "hopper" / "_hopper.pyi"
Def = Union[ast.FunctionDef, ast.AsyncFunctionDef]


def _stub() -> dict[str, ast.AST]:
    tree = ast.parse(STUB.read_text())
    out: dict[str, ast.AST] = {}
    for node in tree.body:
        if isinstance(node, (ast.FunctionDef, ast.ClassDef)):
            out[node.name] = node
        elif isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name):
            out[node.target.id] = node
    return out


def _public(names: list[str]) -> set[str]:
    return {n for n in names if not n.startswith("_")}


def _params(fn: Def) -> list[str]:
    a = fn.args
    names = [x.arg for x in a.posonlyargs + a.args + a.kwonlyargs]
    return [n for n in names if n != "self"]


def _runtime_params(obj: object) -> list[str] | None:
    try:
        sig = inspect.signature(obj)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        return None
    return [p.name for p in sig.parameters.values() if p.kind not in (p.VAR_KEYWORD, p.VAR_POSITIONAL)
            and p.name not in ("self", "$self", "cls", "$cls")]


def test_the_stub_names_every_member_of_the_module() -> None:
    stub = _stub()
    assert _public(list(stub)) == _public(dir(_hopper))
    assert "__version__" in stub


@pytest.mark.parametrize("name", sorted(n for n, v in vars(_hopper).items() if not n.startswith("_")))
def test_stub_signatures_match(name: str) -> None:
    node = _stub()[name]
    obj = getattr(_hopper, name)
    if isinstance(node, ast.AnnAssign):
        # A generic annotation (`list[float]`) names its container type.
        ann = node.annotation.value if isinstance(node.annotation, ast.Subscript) else node.annotation
        assert ast.unparse(ann) == type(obj).__name__, name
        if isinstance(node.annotation, ast.Subscript) and type(obj) is list:
            assert all(type(v).__name__ == ast.unparse(node.annotation.slice) for v in obj), name
        return
    if isinstance(node, ast.FunctionDef):
        assert _params(node) == _runtime_params(obj), name
        return
    assert isinstance(node, ast.ClassDef)
    members = {n.name: n for n in node.body if isinstance(n, ast.FunctionDef)}
    if issubclass(obj, BaseException):
        return
    assert _public(list(members)) == _public(dir(obj)), name
    for m, fn in members.items():
        if m.startswith("__") and m != "__init__":
            continue
        target = obj if m == "__init__" else getattr(obj, m)
        if isinstance(target, property) or m == "__init__" and "**" in ast.unparse(fn.args):
            continue
        got = _runtime_params(target)
        if got is not None and not any(d.id == "property" for d in fn.decorator_list if isinstance(d, ast.Name)):
            assert _params(fn) == got, f"{name}.{m}"


def test_all_lists_what_exists() -> None:
    for name in hopper.__all__:
        assert hasattr(hopper, name), name
    assert len(set(hopper.__all__)) == len(hopper.__all__)


def test_the_exported_schema_tags_are_the_ones_documents_carry() -> None:
    """Readers compare against ``_hopper.*_SCHEMA``: each is the tag of the document it names,
    the study and scorecard ones as the CLI wrote them (crates/hopper-cli/tests/e2e/fixtures)."""
    import json

    small = {"max_steps": 4}
    written = {
        "SIM_SCHEMA": hopper.simulate([2.7] * 2).to_json(),
        "CAMPAIGN_SCHEMA": hopper.optimize(seeds=1, episodes=1, config=small, jobs=1).to_json(),
        "RETURN_MAP_SCHEMA": hopper.return_map([0.03], [0.0], [2.5], jobs=1).to_json(),
        "SWEEP_SCHEMA": hopper.sweep([2.5], cycles=2, jobs=1).to_json(),
        "FIXED_POINTS_SCHEMA": hopper.fixed_points([2.5], [0.03], [0.0], jobs=1).to_json(),
    }
    fixtures = STUB.parents[4] / "crates" / "hopper-cli" / "tests" / "e2e" / "fixtures"
    written["STUDY_SCHEMA"] = (fixtures / "study.json").read_text()
    written["SCORECARD_SCHEMA"] = (fixtures / "scorecard.json").read_text()
    tags = {n: getattr(_hopper, n) for n in dir(_hopper) if n.endswith("_SCHEMA")}
    # The linear-policy and generalization tags are checked where those documents are written
    # (test_feedback.py, train_linear_cmaes.py's replay test).
    # The robustness tag is checked where that document is written (test_robustness.py).
    assert set(tags) == set(written) | {"LINEAR_SCHEMA", "GENERALIZATION_SCHEMA", "ROBUSTNESS_SCHEMA"}
    for name, text in written.items():
        assert json.loads(text)["schema"] == tags[name], name
