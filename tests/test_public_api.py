"""The public surface: what ``gpjax_pump`` declares in ``__all__`` exists, is documented, and is
all a user (and the command line) needs."""

import ast
import inspect
from pathlib import Path

import gpjax_pump as gp

PACKAGE = Path(gp.__file__).resolve().parent

# The names the user's guide and the notebooks rely on.
REQUIRED = (
    "load_pump",
    "build_model",
    "operating_point",
    "solve",
    "simulate",
    "sweep",
    "calibrate",
    "load_performance_csv",
    "load_ripple_csv",
    "iso_vg46",
    "enable_compilation_cache",
    "read_bore_profile",
    "run_in",
    "load_cmm",
    "solve_ripple",
    "load_line",
    "optimise_design",
)


def test_all_lists_every_required_name_and_each_exists():
    assert set(REQUIRED) <= set(gp.__all__)
    assert len(gp.__all__) == len(set(gp.__all__))
    for name in gp.__all__:
        assert hasattr(gp, name), name
        assert not name.startswith("_"), name


def test_every_public_callable_has_a_docstring():
    for name in gp.__all__:
        obj = getattr(gp, name)
        if callable(obj):
            assert inspect.getdoc(obj), name


def test_solve_is_the_pump_solve_not_the_bearing_solve():
    from gpjax_pump import solver as sim

    assert gp.solve is sim.solve


def _imports(path: Path):
    tree = ast.parse(path.read_text(encoding="utf-8"))
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            yield node.level, node.module or "", [a.name for a in node.names]
        elif isinstance(node, ast.Import):
            for a in node.names:
                yield 0, a.name, []


def test_the_command_line_imports_only_public_names_of_the_library():
    bad = []
    for path in sorted((PACKAGE / "cli").glob("*.py")):
        for level, module, names in _imports(path):
            if level == 1 or (level == 0 and not module.startswith("gpjax_pump")):
                continue  # the CLI's own modules, and other packages
            parts = module.split(".")
            private = [p for p in parts if p.startswith("_")]
            private += [n for n in names if n.startswith("_") and not n.startswith("__")]
            if private:
                bad.append(f"{path.name}: from {'.' * level}{module} import {names}")
    assert bad == []


def test_tests_and_notebooks_use_no_private_module_of_the_package():
    root = PACKAGE.parent
    bad = []
    for path in [
        *sorted((root / "tests").glob("*.py")),
        *sorted((root / "notebooks").glob("*.ipynb")),
    ]:
        text = path.read_text(encoding="utf-8")
        for private in ("gpjax_pump._cache", "gpjax_pump._config", "from gpjax_pump import _"):
            if private in text and path.name not in ("test_config.py", "test_public_api.py"):
                bad.append(f"{path.name}: {private}")
    assert bad == []


def test_the_readme_and_the_notebooks_use_only_the_declared_api():
    import json
    import re

    root = PACKAGE.parent
    readme = (root / "README.md").read_text(encoding="utf-8")
    code = re.findall(r"```python\n(.*?)```", readme, re.S)
    for nb in sorted((root / "notebooks").glob("*.ipynb")):
        cells = json.loads(nb.read_text(encoding="utf-8"))["cells"]
        code += ["".join(c["source"]) for c in cells if c["cell_type"] == "code"]
    assert code
    text = "\n".join(code)
    assert re.findall(r"(?:from|import) gpjax_pump\.\w+", text) == []
    used = set(re.findall(r"\bgp\.(\w+)", text))
    assert used and used <= set(gp.__all__), used - set(gp.__all__)
