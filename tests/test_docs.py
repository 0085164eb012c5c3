"""The user documentation: a short README that is the front door, pages that exist,
links and module names that resolve, and CI that runs the README's test command.

Read back from the files themselves (no rendering): the README's Quick start holds
exactly two one-line commands in one fenced block; ``.ci/run`` contains the second
verbatim; every relative link of the README, the docs pages, the scenarios' README
and the changelog points at a file that exists; every ``quadbug_mj/...`` path and
``quadbug_mj.x.y`` module the pages name exists; no page speaks of issue numbers.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
README = REPO / "README.md"
PAGES = sorted((REPO / "docs").glob("*.md"))
ALL_DOCS = [README, REPO / "CHANGELOG.md", REPO / "scenarios" / "README.md", *PAGES]
#: The issue asks for "at most about 200 lines": the front door, not the manual.
README_MAX_LINES = 200
LINK = re.compile(r"\[[^\]]*\]\(([^)#\s]+)(?:#[^)]*)?\)")


def quick_start_commands(text: str) -> list[str]:
    section = text.split("## Quick start", 1)[1].split("\n## ", 1)[0]
    blocks = re.findall(r"```[^\n]*\n(.*?)```", section, flags=re.S)
    assert len(blocks) == 1, f"the Quick start has {len(blocks)} fenced blocks, not one"
    return [line for line in blocks[0].splitlines() if line.strip()]


def test_readme_is_short_and_its_quick_start_two_commands():
    text = README.read_text()
    assert len(text.splitlines()) <= README_MAX_LINES
    commands = quick_start_commands(text)
    assert commands == ['pip install -e . && quadbug fly paper-2', 'pip install -e ".[test]" && pytest']


def test_ci_runs_the_readmes_test_command_verbatim():
    test_command = quick_start_commands(README.read_text())[1]
    ci = (REPO / ".ci" / "run").read_text().splitlines()
    assert test_command in ci


def test_every_docs_page_is_linked_from_the_readme():
    linked = {(README.parent / m).resolve() for m in LINK.findall(README.read_text())}
    assert PAGES and not [p.name for p in PAGES if p.resolve() not in linked]


@pytest.mark.parametrize("page", ALL_DOCS, ids=lambda p: str(p.relative_to(REPO)))
def test_links_resolve(page):
    missing = [target for target in LINK.findall(page.read_text())
               if not re.match(r"[a-z]+://", target) and not (page.parent / target).exists()]
    assert not missing, f"{page.name} links to missing files: {missing}"


@pytest.mark.parametrize("page", ALL_DOCS, ids=lambda p: str(p.relative_to(REPO)))
def test_named_modules_and_paths_exist(page):
    text = page.read_text()
    missing = []
    for path in re.findall(r"\bquadbug_mj/[\w/]+\.py\b", text):
        if not (REPO / path).is_file():
            missing.append(path)
    for dotted in set(re.findall(r"\bquadbug_mj(?:\.\w+)+", text)):
        parts = dotted.split(".")
        # the longest prefix that is a module or package, then at most one attribute
        for k in range(len(parts), 0, -1):
            base = REPO / Path(*parts[:k])
            if base.with_suffix(".py").is_file() or (base / "__init__.py").is_file():
                if len(parts) - k > 1:
                    missing.append(dotted)
                break
        else:
            missing.append(dotted)
    if page.name != "CHANGELOG.md":  # the changelog names the old paths on purpose
        assert not missing, f"{page.name} names what does not exist: {missing}"


@pytest.mark.parametrize("page", ALL_DOCS, ids=lambda p: str(p.relative_to(REPO)))
def test_no_issue_numbers_in_user_documentation(page):
    assert not re.findall(r"\bissues? #?\d+", page.read_text(), flags=re.I)


@pytest.mark.long
def test_the_readmes_environment_example_runs_and_prints_what_the_readme_says():
    """The README's 20-line example of the environments, run as it stands: ten lines,
    Bug2 reaching 9 of the 10 maps and proving map 7's closed room, the random policy
    reaching none (the sentence under the example)."""
    import os
    import subprocess
    import sys

    section = README.read_text().split("## Your own planner", 1)[1].split("\n## ", 1)[0]
    code = re.findall(r"```python\n(.*?)```", section, flags=re.S)[0]
    assert len(code.splitlines()) <= 20
    env = {**os.environ, "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl"), "OPENBLAS_NUM_THREADS": "1"}
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=600, env=env,
                          cwd=REPO)
    assert proc.returncode == 0, proc.stderr
    lines = proc.stdout.strip().splitlines()
    assert len(lines) == 10
    bug2 = [line.split("bug2:")[1].split()[0] for line in lines]
    random = [line.split("random:")[1].split()[0] for line in lines]
    assert bug2.count("reached") == 9 and bug2[7] == "unreachable"
    assert "reached" not in random
    assert "9 of the 10" in section and "map 7" in section
