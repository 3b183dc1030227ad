"""The Python API's HTML docs, rendered by pdoc from the docstrings and the ``.pyi`` stub of the
compiled module, with warnings as errors; then every Sphinx-style cross-reference in them
(``:func:`simulate```, ``:class:`hopper.Robot```, …) is resolved against the installed package,
and the build fails naming any that points nowhere (pdoc itself leaves those as plain text).

    python scripts/python_docs.py [OUT]       # default target/doc/python; needs pdoc

``scripts/build_docs.sh`` runs it after ``cargo doc``; ``tests/python/test_api_docs.py`` runs it
in the test command.
"""

from __future__ import annotations

import importlib
import re
import sys
import warnings
from pathlib import Path

# hopper lists hopper.distributed; hopper._hopper is the compiled module, typed by its .pyi.
MODULES = ("hopper", "hopper._hopper", "hopper.gym", "hopper.figures", "hopper.servo")
ROLE = re.compile(r":(?:py:)?(func|class|meth|attr|data|mod|exc|obj):`~?([^`<]+?)(?:\s*<([^>]+)>)?`")


def _lookup(dotted: str) -> bool:
    """Whether `dotted` names a module, or an attribute (or annotated field) reached from one."""
    parts = dotted.split(".")
    for cut in range(len(parts), 0, -1):
        try:
            obj = importlib.import_module(".".join(parts[:cut]))
        except ImportError:
            continue
        for name in parts[cut:]:
            if hasattr(obj, name):
                obj = getattr(obj, name)
            elif any(name in vars(k).get("__annotations__", {}) for k in getattr(obj, "__mro__", ())):
                return name == parts[-1]  # a field or attribute declared on the class or a base
            else:
                return False
        return True
    return False


def resolves(target: str, module: str, cls: str | None, defined_in: str | None = None) -> bool:
    """`target` resolved as Sphinx would: in the class, the module (and the one the object is
    defined in, for a re-exported object), their parents, or absolute."""
    name = target.strip().removesuffix("()")
    scopes = [cls] if cls else []
    for mod in dict.fromkeys(m for m in (module, defined_in) if m):
        scopes += [".".join(mod.split(".")[:i]) for i in range(mod.count(".") + 1, 0, -1)]
    return any(_lookup(f"{scope}.{name}") for scope in scopes) or _lookup(name)


def broken_references(docs: list) -> list[str]:
    """``where: role`target``` for every reference among the pdoc objects `docs` (and their
    members) that resolves to nothing."""
    import pdoc.doc

    out: list[str] = []
    seen: set[str] = set()

    def walk(d: pdoc.doc.Doc, cls: str | None) -> None:
        if d.fullname in seen:
            return
        seen.add(d.fullname)
        # A class's own docstring speaks from inside the class, as its members' do.
        scope = d.fullname if isinstance(d, pdoc.doc.Class) else cls
        for m in ROLE.finditer(d.docstring or ""):
            role, target = m.group(1), (m.group(3) or m.group(2))
            if not resolves(target, d.modulename, scope, d.taken_from[0]):
                out.append(f"{d.fullname}: :{role}:`{target}`")
        if isinstance(d, pdoc.doc.Class):
            for member in d.own_members:
                walk(member, d.fullname)
        elif isinstance(d, pdoc.doc.Module):
            for member in d.members.values():
                if member.modulename == d.modulename or isinstance(member, pdoc.doc.Module):
                    walk(member, None)

    for d in docs:
        walk(d, None)
    return out


def build(out: Path) -> list[str]:
    """Renders :data:`MODULES` into `out`; returns the broken references (warnings raise)."""
    import pdoc
    import pdoc.doc

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        pdoc.render.configure(docformat="restructuredtext", show_source=False)
        pdoc.pdoc(*MODULES, output_directory=out)
        docs = [pdoc.doc.Module(importlib.import_module(name)) for name in MODULES]
        return broken_references(docs)


def main(argv: list[str]) -> int:
    out = Path(argv[1] if len(argv) > 1 else "target/doc/python")
    broken = build(out)
    for line in broken:
        print(f"broken reference: {line}", file=sys.stderr)
    if broken:
        return 1
    print(f"{out}/index.html")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
