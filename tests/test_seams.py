"""The package's seams: no private names across modules, no kind tests outside the kinds.

Both are counted on the source by an AST walk, so a change that reaches into another module's
private name or asks a shaper which kind it is (instead of calling its method) fails here.
"""

import ast
import importlib.util
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src"
PACKAGE = SRC / "inputshaping"

# (module, private name) pairs a module may still import from another: none
ALLOWED_PRIVATE: set[tuple[str, str]] = set()

# the protocol and the kinds themselves (and the shaper file format, which reads the "type"
# tag) may ask which kind a shaper is; nobody else
KIND_MODULES = {"protocol.py", "shaper.py", "iir/filter.py", "smoother.py", "schema.py"}
SHAPER_TYPES = {"Shaper", "DigitalShaper", "SosShaper", "Smoother", "ImpulseLike", "FilterLike",
                "SmootherLike", "AnyShaper"}
KIND_TAGS = {"impulse", "digital", "iir", "smoother"}
KIND_PREDICATES = {"is_impulse", "is_filter", "is_smoother"}
# names a shaper goes by, for a table looked up by its kind tag (``TABLE[shaper.kind]``)
SHAPER_NAMES = {"shaper", "sampled", "s", "unit", "base"}
# kind tests still outside KIND_MODULES (see kind_tests): at most this many
MAX_KIND_TESTS = 11


def _modules(package=PACKAGE):
    for path in sorted(package.rglob("*.py")):
        yield path, ast.parse(path.read_text(encoding="utf-8"), str(path))


def _dotted(path: Path, src: Path) -> str:
    parts = list(path.relative_to(src).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _is_module(name: str, src: Path) -> bool:
    path = src.joinpath(*name.split("."))
    if path.with_suffix(".py").exists() or path.is_dir():
        return True
    try:
        return importlib.util.find_spec(name) is not None
    except (ImportError, ValueError):
        return False


def _private(name: str) -> bool:
    return name.startswith("_") and not name.startswith("__")


def private_imports(src: Path = SRC):
    """(module, name, line) for each private name a module takes from another module.

    ``from m import _name`` and ``m._name`` on an imported module ``m``; private modules
    (``_validation``, the compiled ``_ishape_c``) are the package's shared helpers, not private
    names of another module.
    """
    found = []
    for path, tree in _modules(src / "inputshaping"):
        here = _dotted(path, src)
        imported = {}
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom):
                base = node.module or ""
                if node.level:
                    package = here.split(".")[:len(here.split(".")) - node.level + (
                        path.name == "__init__.py")]
                    base = ".".join([*package, *([base] if base else [])])
                if not base.startswith("inputshaping"):
                    continue
                for alias in node.names:
                    full = f"{base}.{alias.name}"
                    if _private(alias.name) and not _is_module(full, src):
                        found.append((here, f"{base}.{alias.name}", node.lineno))
                    elif _is_module(full, src):
                        imported[alias.asname or alias.name] = full
            elif isinstance(node, ast.Import):
                for alias in node.names:
                    if alias.name.startswith("inputshaping"):
                        imported[alias.asname or alias.name] = alias.name
        for node in ast.walk(tree):
            if (isinstance(node, ast.Attribute) and _private(node.attr)
                    and isinstance(node.value, ast.Name) and node.value.id in imported):
                full = f"{imported[node.value.id]}.{node.attr}"
                if not _is_module(full, src):
                    found.append((here, full, node.lineno))
    return found


def _kind_test(node: ast.AST) -> bool:
    if isinstance(node, ast.Call):
        f = node.func
        name = f.id if isinstance(f, ast.Name) else f.attr if isinstance(f, ast.Attribute) else ""
        if name in KIND_PREDICATES:
            return True
        if name == "isinstance" and len(node.args) == 2:
            return bool(SHAPER_TYPES & {n.id if isinstance(n, ast.Name) else n.attr
                                        for n in ast.walk(node.args[1])
                                        if isinstance(n, ast.Name | ast.Attribute)})
    if isinstance(node, ast.Subscript):
        key = node.slice
        return (isinstance(key, ast.Attribute) and key.attr == "kind"
                and isinstance(key.value, ast.Name) and key.value.id in SHAPER_NAMES)
    if isinstance(node, ast.Compare):
        sides = [node.left, *node.comparators]
        tags = {n.value for s in sides for n in ast.walk(s)
                if isinstance(n, ast.Constant) and isinstance(n.value, str)}
        return bool(tags & KIND_TAGS) and any(
            (isinstance(n, ast.Attribute) and n.attr == "kind")
            or (isinstance(n, ast.Name) and n.id == "kind")
            or (isinstance(n, ast.Constant) and n.value == "kind")
            for s in sides for n in ast.walk(s))
    return False


def kind_tests():
    """(module, line) of each test of which kind a shaper is, outside :data:`KIND_MODULES`.

    A call of ``is_impulse``/``is_filter``/``is_smoother``, an ``isinstance`` against a shaper
    class or protocol, a comparison of a ``kind`` with a kind tag (``"impulse"``,
    ``"digital"``, ``"iir"``, ``"smoother"``), or a table looked up by a shaper's kind.
    """
    found = []
    for path, tree in _modules():
        rel = path.relative_to(PACKAGE).as_posix()
        if rel in KIND_MODULES:
            continue
        found += [(rel, node.lineno) for node in ast.walk(tree) if _kind_test(node)]
    return sorted(found)


def test_no_private_names_across_modules():
    found = [f for f in private_imports() if (f[0], f[1]) not in ALLOWED_PRIVATE]
    assert not found, "private names imported across modules (make them public):\n" + "\n".join(
        f"{m}:{line} takes {name}" for m, name, line in found)


def test_kind_tests_stay_in_the_kinds():
    found = kind_tests()
    assert len(found) <= MAX_KIND_TESTS, (
        f"{len(found)} kind tests outside the kind modules (at most {MAX_KIND_TESTS}); call "
        "the shaper's method instead:\n" + "\n".join(f"{m}:{line}" for m, line in found))


@pytest.mark.parametrize(("source", "expected"), [
    ("is_filter(s)", True), ("isinstance(s, Shaper | SosShaper)", True),
    ("s.kind == 'digital'", True), ("getattr(s, 'kind', None) == 'iir'", True),
    ("kind in ('impulse', 'digital')", True), ("body.system.kind != 'mode'", False),
    ("PRINTERS[shaper.kind]", True), ("KINDS[c.kind]", False),
    ("isinstance(s, dict)", False), ("s.fs is None", False)])
def test_kind_test_detector(source, expected):
    assert _kind_test(ast.parse(source, mode="eval").body) is expected


def test_private_import_detector(tmp_path):
    pkg = tmp_path / "inputshaping"
    pkg.mkdir()
    (pkg / "b.py").write_text("_hidden = _also = 1\n")
    (pkg / "a.py").write_text("from inputshaping.b import _hidden\nfrom inputshaping import "
                              "b\nx = b._also\nfrom inputshaping import _validation\n")
    found = {name for _, name, _ in private_imports(tmp_path)}
    assert found == {"inputshaping.b._hidden", "inputshaping.b._also"}
