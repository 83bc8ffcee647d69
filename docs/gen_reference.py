"""Reference pages generated from the code, so that they cannot drift (an MkDocs hook).

Two markers in the Markdown pages are replaced when the site is built:

``<!-- generated: scene-keys -->``
    every scene key: its default, unit and description from the field metadata of the dataclasses in
    ``sim/scenes/scene.py`` (``key(default, unit, doc)``), and its bounds as the one validation pass
    (``sim/scenes/validate.py``) states them: each key is set to out-of-range values of its type in the
    shipped scenes, and the reasons the validator gives for that key are listed.
``<!-- generated: command-line -->``
    every option of ``tricontact`` and ``tricontact sweep`` from their argparse parsers.

The docstrings' Sphinx roles (``:func:`x```) are shown as code in the rendered pages.

``python docs/gen_reference.py scene-keys`` (or ``command-line``) prints the generated Markdown.
"""
from __future__ import annotations

import argparse
import ast
import dataclasses
import math
import re
import sys
import warnings
from pathlib import Path
from typing import Any, Iterator

try:
    from mkdocs.plugins import event_priority
except ImportError:                 # run as a script (python docs/gen_reference.py) without the docs extra
    def event_priority(priority: int):
        return lambda f: f

#: Marker of the scene-key reference in a page.
SCENE_MARKER = "<!-- generated: scene-keys -->"
#: Marker of the command-line reference in a page.
CLI_MARKER = "<!-- generated: command-line -->"

#: Marker of the API page's table of public constants.
CONSTANTS_MARKER = "<!-- generated: api-constants -->"

#: Out-of-range probes per value type: what the validator is asked about each key.
PROBES: dict[str, tuple[Any, ...]] = {
    "float": (math.nan, -1.0, 0.0, 1e300, -1e300),
    "int": (-1, 0, 10**9),
    "str": ("?",),
    "bool": (True, False),
    "vector": ([math.nan] * 3, [0.0] * 3, [-1.0] * 3, [1e300] * 3),
}


@dataclasses.dataclass(frozen=True)
class KeyDoc:
    """One scene key as the reference prints it."""

    key: str          # dotted, as in --set (``cart.mass``; ``initial.etaN``)
    kind: str         # float | int | str | bool | vector | table
    default: Any
    unit: str
    doc: str
    bounds: tuple[str, ...]


def _kind(default: Any) -> str:
    if isinstance(default, bool):
        return "bool"
    if isinstance(default, int):
        return "int"
    if isinstance(default, float):
        return "float"
    if isinstance(default, str):
        return "str"
    if isinstance(default, tuple):
        return "vector"
    return "table"


def scene_fields() -> Iterator[tuple[str, dataclasses.Field]]:
    """``(dotted key, field)`` of every scene key, the top-level keys first, then section by section."""
    from tricontact.sim.scenes import scene as scene_module

    for f in dataclasses.fields(scene_module.Scene):
        if f.name not in scene_module._SECTIONS:
            yield f.name, f
    for sec, cls in scene_module._SECTIONS.items():
        for f in dataclasses.fields(cls):
            yield f"{sec}.{f.name}", f


def _default(f: dataclasses.Field) -> Any:
    return f.default_factory() if f.default is dataclasses.MISSING else f.default


def _probe(key: str, kind: str) -> tuple[str, ...]:
    """The validator's reasons for out-of-range values of ``key``, in the first shipped scene that has any."""
    from tricontact.sim import SceneError, available_scenes, load_scene
    from tricontact.sim.scenes.scene import scene_from_dict, scene_to_dict

    sec, _, name = key.partition(".")
    if kind == "table":             # initial.eta, initial.eta_dot: probe mode 1 and a mode beyond the basis
        probes = [(f"{name}1", v) for v in (math.nan, 1e300)] + [(f"{name}9999", 1.0)]
        match = f"{sec}.{name}"
    else:
        probes = [(name, v) for v in PROBES.get(kind, ())]
        match = key
    scenes = ["paper"] + [n for n in available_scenes() if n != "paper"]
    for scene_name in scenes:
        base = scene_to_dict(load_scene(scene_name))
        reasons: list[str] = []
        for field_name, value in probes:
            data = {k: (dict(v) if isinstance(v, dict) else v) for k, v in base.items()}
            data.setdefault(sec, {})[field_name] = value
            try:
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore", RuntimeWarning)     # the probes' overflows
                    scene_from_dict(data)
            except SceneError as exc:
                param = exc.parameter
                if "/" in param:            # cart.leg_a/leg_b/leg_c: a check of several keys at once
                    head, *rest = param.split("/")
                    param = match if match in [head] + [f"{sec}.{r}" for r in rest] else head
                if (param == match or param.startswith(match + "[") or param.startswith(match)
                        and param[len(match):].isdigit()) and exc.reason not in reasons:
                    reasons.append(exc.reason)
        if reasons:
            return tuple(reasons if scene_name == "paper" else [f"{r} (scene {scene_name})" for r in reasons])
    return ()


def scene_keys() -> list[KeyDoc]:
    """Every scene key with its default, unit, description and the validator's bounds."""
    out = []
    for key, f in scene_fields():
        kind = _kind(_default(f))
        shown = key.replace("initial.eta_dot", "initial.eta_dotN") if key == "initial.eta_dot" else (
            "initial.etaN" if key == "initial.eta" else key)
        out.append(KeyDoc(shown, kind, _default(f), f.metadata.get("unit", ""), f.metadata.get("doc", ""),
                          _probe(key, kind) if "." in key else ()))
    return out


def _fmt(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return f'"{value}"'
    if isinstance(value, tuple):
        return "[" + ", ".join(_fmt(v) for v in value) + "]"
    if isinstance(value, float) and math.isinf(value):
        return "inf"
    if isinstance(value, dict):
        return ", ".join(f"eta{k} = {v:g}" for k, v in value.items()) or "all 0"
    return f"{value:g}" if isinstance(value, float) else str(value)


def _cell(text: str) -> str:
    return text.replace("|", "\\|").replace("\n", " ")


def scene_reference_markdown() -> str:
    """The scene-key reference: one table per section."""
    keys = scene_keys()
    lines: list[str] = []
    section = None
    for k in keys:
        sec = k.key.split(".")[0] if "." in k.key else "(top level)"
        if sec != section:
            section = sec
            title = "Top-level keys" if sec == "(top level)" else f"`[{sec}]`"
            lines += ["", f"### {title}", "", "| key | default | unit | description | bounds and refusals "
                      "(the validator's words) |", "|---|---|---|---|---|"]
        bounds = "; ".join(f"{b}" for b in k.bounds) or "(any value of its type)"
        lines.append(f"| `{k.key}` | `{_cell(_fmt(k.default))}` | {_cell(k.unit)} | {_cell(k.doc)} | {_cell(bounds)} |")
    return "\n".join(lines) + "\n"


def _option_rows(parser: argparse.ArgumentParser) -> Iterator[tuple[str, list[str]]]:
    for group in parser._action_groups:
        rows = []
        for action in group._group_actions:
            if isinstance(action, argparse._HelpAction):
                continue
            names = ", ".join(f"`{s}`" for s in action.option_strings) or f"`{action.dest}`"
            if action.choices:
                value = " \\| ".join(f"`{c}`" for c in action.choices)
            elif action.nargs == 0:
                value = "(flag)"
            else:
                value = f"`{action.metavar or action.dest.upper()}`"
            default = "" if action.default in (None, False, [], argparse.SUPPRESS) else f"`{_fmt(action.default)}`"
            rows.append(f"| {names} | {value} | {default} | {_cell(action.help or '')} |")
        if rows:
            yield group.title or "options", rows


def cli_reference_markdown() -> str:
    """The command-line reference: every option of both parsers, group by group."""
    from tricontact.app.cli import build_parser
    from tricontact.app.sweep_command import build_parser as build_sweep_parser

    lines: list[str] = []
    for title, parser in (("`tricontact`", build_parser()), ("`tricontact sweep`", build_sweep_parser())):
        lines += ["", f"### {title}", "", _cell(parser.description or "")]
        for group, rows in _option_rows(parser):
            lines += ["", f"**{group.capitalize()}**", "", "| option | value | default | what it does |",
                      "|---|---|---|---|", *rows]
    return "\n".join(lines) + "\n"


def public_constants() -> list[tuple[str, str, str]]:
    """``(name, value, comment)`` of every public name of ``tricontact.sim`` that is neither a class nor a function.

    The comment is the block of ``#:`` lines above the name's assignment (or above the run of assignments it is
    part of) in the module that defines it; ``__version__`` is the package version.
    """
    import inspect

    import tricontact.sim as sim

    root = Path(sim.__file__).parent
    home = {}                          # name -> the module file tricontact.sim imports it from
    for node in ast.parse((root / "__init__.py").read_text()).body:
        if isinstance(node, ast.ImportFrom) and node.level == 1 and node.module:
            for alias in node.names:
                home[alias.asname or alias.name] = root / (node.module.replace(".", "/") + ".py")
    out = []
    for name in sim.__all__:
        obj = getattr(sim, name)
        if inspect.isclass(obj) or inspect.isroutine(obj):
            continue
        comment = "The package version." if name == "__version__" else ""
        pattern = re.compile(rf"^{re.escape(name)}\s*(:[^=]*)?=")
        lines = home[name].read_text().splitlines()
        hits = [k for k, line in enumerate(lines) if pattern.match(line)]
        if hits:
            k = hits[0] - 1
            while k >= 0 and re.match(r"^[A-Z_][A-Z0-9_]*\s*(:[^=]*)?=", lines[k]):     # a run of assignments
                k -= 1
            block = []
            while k >= 0 and lines[k].startswith("#:"):
                block.insert(0, lines[k][2:].strip())
                k -= 1
            comment = " ".join(block) or comment
        comment = re.sub(r":(?:mod|func|data|class|meth):`~?([^`]+)`", r"`\1`", comment).replace("``", "`")
        value = repr(obj) if not isinstance(obj, dict) else "{" + ", ".join(repr(key) for key in obj) + "}"
        out.append((name, value, comment))
    return out


def constants_markdown() -> str:
    """The API page's table of public constants."""
    lines = ["| name | value | what it is |", "|---|---|---|"]
    for name, value, comment in public_constants():
        lines.append(f"| `{name}` | `{_cell(value)}` | {_cell(comment)} |")
    return "\n".join(lines) + "\n"


#: Where the build lays out the installed package tree for mkdocstrings (``paths`` in mkdocs.yml), from the top.
PACKAGE_TREE = "build/docs-pkg"


def package_tree(top: Path) -> Path:
    """Symlinks that lay the checkout out as the installed package: ``tricontact/{sim,app,assets}``.

    pyproject.toml maps ``tricontact.sim`` to ``sim/`` (and so on); mkdocstrings' static reader cannot follow
    that mapping, so the site is built from this tree.
    """
    tree = top / PACKAGE_TREE / "tricontact"
    tree.mkdir(parents=True, exist_ok=True)
    links = {"__init__.py": top / "tricontact" / "__init__.py", "__main__.py": top / "tricontact" / "__main__.py",
             "sim": top / "sim", "app": top / "app", "assets": top / "assets"}
    for name, target in links.items():
        link = tree / name
        if link.is_symlink() and link.resolve() == target.resolve():
            continue
        if link.is_symlink() or link.exists():
            link.unlink()
        link.symlink_to(target.resolve())
    return tree.parent


@event_priority(100)        # before mkdocstrings' own on_config, which resolves its paths
def on_config(config: Any) -> Any:
    """MkDocs hook: make the package tree mkdocstrings reads, before mkdocstrings looks for it."""
    package_tree(Path(config.config_file_path).parent)
    return config


def on_page_markdown(markdown: str, page: Any, config: Any, files: Any) -> str:
    """MkDocs hook: put the generated references where their markers are."""
    if SCENE_MARKER in markdown:
        markdown = markdown.replace(SCENE_MARKER, scene_reference_markdown())
    if CLI_MARKER in markdown:
        markdown = markdown.replace(CLI_MARKER, cli_reference_markdown())
    if CONSTANTS_MARKER in markdown:
        markdown = markdown.replace(CONSTANTS_MARKER, constants_markdown())
    return markdown


#: A Sphinx cross-reference role as the docstrings write it (``:func:`name```), once rendered to HTML.
ROLE_HTML = re.compile(r":(?:func|mod|class|data|meth|attr|exc|obj):<code>(~?)([^<]*)</code>")


def on_page_content(html: str, page: Any, config: Any, files: Any) -> str:
    """MkDocs hook: the docstrings' Sphinx roles shown as code (``~a.b.C`` as ``C``), not as role markup."""
    return ROLE_HTML.sub(lambda m: f"<code>{m.group(2).rsplit('.', 1)[-1] if m.group(1) else m.group(2)}</code>", html)


def main(argv: list[str] | None = None) -> int:
    """Print one generated reference (``scene-keys`` or ``command-line``)."""
    parser = argparse.ArgumentParser(description="Print a generated reference page's Markdown.")
    parser.add_argument("which", choices=("scene-keys", "command-line"))
    args = parser.parse_args(argv)
    print(scene_reference_markdown() if args.which == "scene-keys" else cli_reference_markdown())
    return 0


if __name__ == "__main__":
    sys.exit(main())
