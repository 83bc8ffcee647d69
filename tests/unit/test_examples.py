"""Every example in examples/ runs, at its reduced settings (``--quick``), and writes its picture.

Each example is a numbered script with a typed ``main(argv) -> int``, argparse and a docstring saying what it
shows; this test imports each by path and calls ``main(["--quick", "--out", ...])`` in this process (the
imports and the compiled kernel are shared, so the whole set takes seconds, not minutes).
"""
from __future__ import annotations

import importlib.util
import inspect
import os
import re
import shutil
import sys
import warnings
from pathlib import Path

import pytest

from ..ccx import REQUIRE_ENV

ROOT = Path(__file__).resolve().parents[2]
EXAMPLES = sorted(p for p in (ROOT / "examples").glob("[0-9][0-9]_*.py"))
#: Longest an example may be, lines: one thing taught, readable in one screen or two.
MAX_EXAMPLE_LINES = 80


def load(path: Path):
    spec = importlib.util.spec_from_file_location(f"example_{path.stem}", path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module                 # dataclasses look their module up there
    spec.loader.exec_module(module)
    return module


def test_examples_are_numbered_in_order():
    numbers = [int(p.name[:2]) for p in EXAMPLES]
    assert numbers == list(range(1, len(EXAMPLES) + 1)), [p.name for p in EXAMPLES]


@pytest.mark.parametrize("path", EXAMPLES, ids=[p.stem for p in EXAMPLES])
def test_example_runs_quick_and_draws(path: Path, tmp_path: Path):
    module = load(path)
    assert module.__doc__ and len(module.__doc__.splitlines()[0]) > 20, "a docstring saying what it shows"
    assert len(path.read_text().splitlines()) <= MAX_EXAMPLE_LINES
    hints = inspect.get_annotations(module.main)
    assert hints.get("return") == "int", "main() -> int"
    missing = [program for program in getattr(module, "REQUIRES", ()) if shutil.which(program) is None]
    if missing:
        assert not os.environ.get(REQUIRE_ENV), f"{REQUIRE_ENV} is set but {missing} is not on PATH"
        pytest.skip(f"{missing} not installed (CI installs them)")
    work = ["--work", str(tmp_path)] if hasattr(module, "REQUIRES") else []   # an external tool's files: here
    out = tmp_path / f"{path.stem}.png"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)      # a mode count that splits an equal-frequency pair
        status = module.main(["--quick", "--out", str(out), *work])
    assert status == 0
    assert out.stat().st_size > 10_000                    # a drawn figure, not an empty canvas


@pytest.mark.parametrize("path", EXAMPLES, ids=[p.stem for p in EXAMPLES])
def test_example_picture_is_in_the_gallery(path: Path):
    gallery = (ROOT / "docs" / "examples.md").read_text()
    assert f"img/examples/{path.stem}.png" in gallery
    assert (ROOT / "docs" / "img" / "examples" / f"{path.stem}.png").is_file()
    assert re.search(rf"examples/{re.escape(path.name)}", gallery)
