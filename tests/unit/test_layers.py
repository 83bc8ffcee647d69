"""The import-layering contract: the house's layers import downward only, and nothing imports in a circle.

Read from the source (every ``import`` statement, function-level ones included), not from a run:

* ``sim``'s layers, bottom to top, are :data:`SIM_LAYERS`; a module may import modules of its own
  layer or of a lower one, never of a higher one, and never the package itself (``tricontact.sim``'s
  ``__init__`` is the public facade over all layers);
* no cycle among the modules of ``sim`` and ``app`` (within a layer too);
* ``sim`` imports neither ``app`` nor viser;
* ``app`` imports ``sim`` through its public API only (:data:`SIM_PUBLIC`).
"""
from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
#: Installed package name of each top-level folder (pyproject.toml's package-dir).
FOLDERS = {"sim": "tricontact.sim", "app": "tricontact.app", "assets": "tricontact.assets"}
#: sim's layers, bottom to top (sim/__init__.py's docstring describes each).
SIM_LAYERS = ("core", "kernel", "scenes", "bodies", "model", "contact", "dynamics", "observables", "integrators", "io",
              "runner", "sweep")
#: What app may import of sim: the package's public names and the sweep layer's API.
SIM_PUBLIC = ("tricontact.sim", "tricontact.sim.sweep")


def modules() -> dict[str, Path]:
    """Installed module name -> file, for every module of the folders in :data:`FOLDERS`."""
    out = {}
    for folder, package in FOLDERS.items():
        for f in sorted((ROOT / folder).rglob("*.py")):
            parts = list(f.relative_to(ROOT / folder).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts = parts[:-1]
            out[".".join([package, *parts])] = f
    return out


def imports(name: str, path: Path, known: dict[str, Path]) -> set[str]:
    """Absolute names of the project modules ``name`` imports (a name taken from a package
    counts as that package's module when it is one, else as the package)."""
    is_package = path.name == "__init__.py"
    package = name if is_package else name.rpartition(".")[0]
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        targets = []
        if isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join(base + ([node.module] if node.module else []))
            else:
                base = node.module or ""
            targets = [f"{base}.{a.name}" if f"{base}.{a.name}" in known else base for a in node.names]
        for t in targets:
            while t and t not in known:
                t = t.rpartition(".")[0]
            if t and t != name:
                found.add(t)
    return found


def graph() -> dict[str, set[str]]:
    known = modules()
    return {name: imports(name, path, known) for name, path in known.items()}


def layer_of(module: str) -> int | None:
    """Index of a sim module's layer in :data:`SIM_LAYERS` (None: the package itself, or not sim)."""
    parts = module.split(".")
    if parts[:2] != ["tricontact", "sim"] or len(parts) < 3:
        return None
    return SIM_LAYERS.index(parts[2])


def test_every_sim_module_is_in_a_layer():
    unplaced = [m for m in modules() if m.startswith("tricontact.sim.") and m.split(".")[2] not in SIM_LAYERS]
    assert not unplaced, f"modules outside the layers {SIM_LAYERS}: {unplaced}"


def test_sim_imports_downward_only():
    climbs = []
    for module, targets in graph().items():
        own = layer_of(module)
        if own is None:
            continue
        for t in targets:
            if t == "tricontact.sim":
                climbs.append(f"{module} -> the package tricontact.sim (import the module that defines it)")
            elif layer_of(t) is not None and layer_of(t) > own:
                climbs.append(f"{module} ({SIM_LAYERS[own]}) -> {t} ({SIM_LAYERS[layer_of(t)]})")
            elif t.startswith(("tricontact.app", "tricontact.assets")):
                climbs.append(f"{module} -> {t}")
    assert not climbs, "imports that climb a layer:\n" + "\n".join(sorted(climbs))


def test_sim_never_imports_viser_or_the_app():
    bad = []
    for name, path in modules().items():
        if not name.startswith("tricontact.sim"):
            continue
        for node in ast.walk(ast.parse(path.read_text())):
            names = ([a.name for a in node.names] if isinstance(node, ast.Import)
                     else [node.module or ""] if isinstance(node, ast.ImportFrom) and not node.level else [])
            bad += [f"{name} imports {n}" for n in names if n.split(".")[0] in ("viser", "app")]
    assert not bad, bad


def test_app_uses_the_public_api_of_sim_only():
    private = [f"{m} -> {t}" for m, targets in graph().items() if m.startswith("tricontact.app")
               for t in targets if t.startswith("tricontact.sim") and t not in SIM_PUBLIC]
    assert not private, "app imports sim's internals:\n" + "\n".join(sorted(private))


def test_no_import_cycles():
    g = graph()
    index, low, stack, on, cycles, counter = {}, {}, [], set(), [], [0]

    def strong(v):                           # Tarjan's strongly connected components
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in g[v]:
            if w not in index:
                strong(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                cycles.append(sorted(comp))

    for v in g:
        if v not in index:
            strong(v)
    assert not cycles, f"import cycles: {cycles}"


def test_the_contract_sees_an_import_that_climbs(tmp_path):
    """The checker itself: a lower layer importing a higher one is found (the contract can fail)."""
    f = tmp_path / "errors.py"
    f.write_text("from ..integrators import stepper\n")
    known = {"tricontact.sim.core.errors": f, "tricontact.sim.integrators.stepper": f,
             "tricontact.sim.integrators": f}
    targets = imports("tricontact.sim.core.errors", f, known)
    assert targets == {"tricontact.sim.integrators.stepper"}
    assert layer_of("tricontact.sim.integrators.stepper") > layer_of("tricontact.sim.core.errors")


#: The house's size limits on ``sim``: a module's lines, a function's lines (``def`` to its end) and parameters
#: (every kind): past them a unit does more than one thing or takes what belongs in a named value.
MAX_MODULE_LINES, MAX_FUNCTION_LINES, MAX_PARAMETERS = 800, 100, 12


def test_no_sim_module_or_function_is_over_the_size_limits():
    over = []
    for path in sorted((ROOT / "sim").rglob("*.py")):
        text = path.read_text()
        name = path.relative_to(ROOT)
        if len(text.splitlines()) > MAX_MODULE_LINES:
            over.append(f"{name}: {len(text.splitlines())} lines")
        for node in ast.walk(ast.parse(text)):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                a = node.args
                n_params = len(a.posonlyargs) + len(a.args) + len(a.kwonlyargs) + (a.vararg is not None) + \
                    (a.kwarg is not None)
                if node.end_lineno - node.lineno + 1 > MAX_FUNCTION_LINES or n_params > MAX_PARAMETERS:
                    over.append(f"{name}:{node.lineno} {node.name}: {node.end_lineno - node.lineno + 1} lines, "
                                f"{n_params} parameters")
    assert not over, over
