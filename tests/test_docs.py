"""Every ```python block of the README and of docs/*.md runs as written.

Each block is a whole program. It runs in a fresh folder laid out like the repository's root (``python/``,
``tests/`` and the other top-level entries linked in, ``../shared`` beside it when the repository has one), so
the relative paths the documentation uses resolve while whatever a block writes lands in the temporary folder.
Blocks that call ``align_corpus`` or have an ``if __name__ == "__main__":`` guard run as a saved script in a
subprocess, twice in a row, as a user would run them (marked ``slow``, as the other tests that start
subprocesses); the others are executed in this process, with ``__name__ == "__main__"``. A block
that reads ``../shared/mocap`` skips, saying so, where that folder is absent. The markdown of the README is
also held to its own rules: lines of at most 130 characters outside the tables that the benchmark scripts
write, every block those scripts own present once, and links to files that exist.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
import warnings
from dataclasses import dataclass
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SHARED = ROOT.parent / "shared"
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("**/*.md"))]
FENCE = re.compile(r"^```python[^\n]*\n(.*?)^```[ \t]*$", re.M | re.S)


@dataclass(frozen=True)
class Block:
    page: Path
    line: int
    code: str

    @property
    def id(self) -> str:
        return f"{self.page.relative_to(ROOT)}:{self.line}"

    @property
    def as_script(self) -> bool:
        return "__main__" in self.code or "align_corpus" in self.code


def python_blocks(page: Path) -> list[Block]:
    text = page.read_text(encoding="utf-8")
    return [Block(page, text.count("\n", 0, m.start()) + 2, m.group(1)) for m in FENCE.finditer(text)]


BLOCKS = [block for page in PAGES for block in python_blocks(page)]


def test_the_collector_finds_the_blocks() -> None:
    """The fence pattern against a hand-counted page, and blocks found where the documentation has them."""
    sample = "text\n```python\nx = 1\n```\n\n```bash\nls\n```\n```python title=\"t.py\"\ny = 2\nz = 3\n```\n"
    page = ROOT / "sample.md"
    found = [(m.group(1), sample.count("\n", 0, m.start()) + 2) for m in FENCE.finditer(sample)]
    assert found == [("x = 1\n", 3), ("y = 2\nz = 3\n", 10)]
    assert Block(page, 3, "").id == "sample.md:3"
    per_page = {block.page.name for block in BLOCKS}
    assert {"README.md", "getting-started.md", "methods.md", "file-formats.md"} <= per_page
    assert sum(block.as_script for block in BLOCKS) >= 1  # the corpus example runs as a script


@pytest.fixture
def root_like(tmp_path: Path) -> Path:
    """A folder that reads like the repository's root (its entries linked in), with ``../shared`` beside it."""
    work = tmp_path / "repo"
    work.mkdir()
    for entry in ROOT.iterdir():
        if entry.name not in {".git", "target"} and not entry.name.startswith("."):
            (work / entry.name).symlink_to(entry)
    if SHARED.is_dir():
        (tmp_path / "shared").symlink_to(SHARED)
    return work


@pytest.mark.parametrize(
    "block", [pytest.param(b, id=b.id, marks=[pytest.mark.slow] if b.as_script else []) for b in BLOCKS]
)
def test_python_block_runs_as_written(block: Block, root_like: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    if "../shared/mocap" in block.code and not (SHARED / "mocap").is_dir():
        pytest.skip(f"{block.id} reads ../shared/mocap, which is not beside this repository")
    if block.as_script:
        script = root_like / "example.py"
        script.write_text(block.code, encoding="utf-8")
        env = {**os.environ, "MPLBACKEND": "Agg"}
        for attempt in ("first", "second"):  # twice in a row: a second run finds the first one's output
            run = subprocess.run(
                [sys.executable, script.name], cwd=root_like, env=env, capture_output=True, text=True, timeout=300
            )
            assert run.returncode == 0, f"{block.id} failed as a script ({attempt} run):\n{run.stdout}\n{run.stderr}"
            assert "Traceback" not in run.stderr, f"{block.id} ({attempt} run):\n{run.stderr}"
        return
    monkeypatch.chdir(root_like)
    pytest.importorskip("matplotlib").use("Agg")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # a block's doubtful-result warnings are part of what it shows
        exec(compile(block.code, block.id, "exec"), {"__name__": "__main__"})


#: The blocks that benches/ rewrite in the README (the others are on docs/performance.md).
README_BLOCKS = ("eval_out_of_sample", "bench_dtw")


def test_readme_lines_and_benchmark_blocks() -> None:
    sys.path.insert(0, str(ROOT / "benches"))
    try:
        from _readme import BLOCKS as OWNERS
    finally:
        sys.path.remove(str(ROOT / "benches"))
    for name, path in OWNERS.items():
        text = path.read_text(encoding="utf-8")
        assert text.count(f"<!-- {name}:begin -->") == 1 and text.count(f"<!-- {name}:end -->") == 1, (name, path)
    assert {name for name, path in OWNERS.items() if path.name == "README.md"} == set(README_BLOCKS)
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    outside = re.sub(r"<!-- (\w+):begin -->.*?<!-- \1:end -->", "", readme, flags=re.S)
    long = [line for line in outside.splitlines() if len(line) > 130]
    assert not long, f"README lines over 130 characters: {long}"
    for target in re.findall(r"\]\(((?:docs/)?[\w./-]+\.(?:md|png))(?:#[\w-]+)?\)", readme):
        assert (ROOT / target).is_file(), f"the README links to {target}, which does not exist"
