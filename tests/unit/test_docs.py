"""The documentation's contracts: every scene key has a unit and a description and is in the generated
reference; every public name is documented; the command-line reference has every option; the README is a front
page whose commands are CI's; no page names an issue number; a trajectory shows itself in a notebook.

The site itself is built in strict mode by ``.ci/run`` (``mkdocs build --strict``: broken links and anchors fail).
"""
from __future__ import annotations

import dataclasses
import importlib.util
import re
import sys
from pathlib import Path

import numpy as np
import pytest

import tricontact.sim as sim
from tricontact.sim import Trajectory

ROOT = Path(__file__).resolve().parents[2]
#: The README is a front page: at most this many lines, none longer than README_WIDTH characters.
README_LINES = 120
README_WIDTH = 120
#: The README's test command, which .ci/run runs as it is.
TEST_COMMAND = '.venv/bin/python -m pytest -q'
INSTALL_TEST = 'python3 -m venv .venv && .venv/bin/pip install -e ".[test]" && .venv/bin/python -m pytest -q'
INSTALL_RUN = "python3 -m venv .venv && .venv/bin/pip install -e . && .venv/bin/python -m tricontact"
#: An issue-tracker reference ("issue 4", "issues 5 and 16"): history, which belongs in git, not in the docs.
ISSUE_RE = re.compile(r"\bissues? \d+", re.IGNORECASE)
#: Pages exempt from the issue-number check: none.
ISSUE_FREE_EXCEPTIONS: tuple[str, ...] = ()


@pytest.fixture(scope="module")
def gen():
    spec = importlib.util.spec_from_file_location("gen_reference", ROOT / "docs" / "gen_reference.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module                 # dataclasses look their module up there
    spec.loader.exec_module(module)
    return module


def test_every_scene_key_has_a_unit_and_a_description(gen):
    missing = [key for key, f in gen.scene_fields()
               if not f.metadata.get("unit", "").strip() or not f.metadata.get("doc", "").strip()]
    assert not missing, f"scene keys without unit or description (key(default, unit, doc)): {missing}"


def test_the_scene_reference_lists_every_key_with_its_unit(gen):
    text = gen.scene_reference_markdown()
    for key, f in gen.scene_fields():
        shown = {"initial.eta": "initial.etaN", "initial.eta_dot": "initial.eta_dotN"}.get(key, key)
        assert f"| `{shown}` |" in text, key
    rows = {k.key: k for k in gen.scene_keys()}
    assert rows["cart.mass"].unit == "kg" and "must be finite and > 0" in rows["cart.mass"].bounds
    assert any("0.5" in b for b in rows["plate.poisson_ratio"].bounds)         # the validator's (-1, 0.5)
    assert any("one of" in b for b in rows["solver.method"].bounds)


def test_every_public_name_is_documented(gen):
    api = (ROOT / "docs" / "api.md").read_text()
    directives = set(re.findall(r"^::: tricontact\.sim\.(\w+)$", api, re.MULTILINE))
    constants = {name: comment for name, _, comment in gen.public_constants()}
    for name in sim.__all__:
        obj = getattr(sim, name)
        if name in constants:
            assert constants[name], f"{name}: no #: comment at its definition"
        else:
            assert name in directives, f"{name} is not on docs/api.md"
            assert (obj.__doc__ or "").strip(), f"{name} has no docstring"


def test_the_command_line_reference_has_every_option(gen):
    from tricontact.app.cli import build_parser
    from tricontact.app.sweep_command import build_parser as build_sweep_parser

    text = gen.cli_reference_markdown()
    for parser in (build_parser(), build_sweep_parser()):
        for action in parser._actions:
            if action.dest == "help":
                continue
            for option in action.option_strings:
                assert f"`{option}`" in text, option


def test_readme_is_a_front_page_with_cis_commands():
    lines = (ROOT / "README.md").read_text().splitlines()
    assert len(lines) <= README_LINES, len(lines)
    long = [(k + 1, len(line)) for k, line in enumerate(lines) if len(line) > README_WIDTH]
    assert not long, long
    assert INSTALL_RUN in lines and INSTALL_TEST in lines
    ci = (ROOT / ".ci" / "run").read_text().splitlines()
    assert TEST_COMMAND in ci                                     # exactly the README's test command


def test_no_page_names_an_issue_number():
    """No issue number in a page, a shipped scene, an example, or the source's comments and docstrings."""
    pages = [ROOT / "README.md", ROOT / "CHANGELOG.md", *sorted((ROOT / "docs").glob("*.md"))]
    for folder in ("sim", "app", "examples", "benchmarks"):
        pages += sorted(p for p in (ROOT / folder).rglob("*")
                        if p.suffix in (".py", ".toml", ".md") and "__pycache__" not in p.parts)
    found = [(str(p.relative_to(ROOT)), m.group(0)) for p in pages if p.name not in ISSUE_FREE_EXCEPTIONS
             for m in ISSUE_RE.finditer(p.read_text())]
    assert not found, found


def test_a_trajectory_shows_a_summary_and_its_fig4_in_a_notebook():
    t = np.linspace(0.0, 1.0, 11)
    names = ("t", "X", "roll", "pitch", "w_mid", "energy", "residual")
    data = np.column_stack([t, 12 + 0.1 * t, 0.01 * t, 0.002 * t, -0.3 + 0.01 * t, 45.5 + 1e-10 * t, 1e-14 + 0 * t])
    traj = Trajectory(names, data, "finished at t = 1 s", True, {"scene": "paper"})
    html = traj._repr_html_()
    assert "<table>" in html and "paper" in html and "finished at t = 1 s" in html
    assert "11 x 7 channels" in html and "1e-14 m" in html
    assert html.count("data:image/png;base64,") == 1
    bare = Trajectory(("t", "X"), data[:, :2])                     # no Fig. 4 channels: the table alone
    assert "<img" not in bare._repr_html_() and "X range" in bare._repr_html_()
