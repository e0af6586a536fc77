"""Every code block of the README runs as written.

``python`` blocks are executed; ``toml`` blocks are read by :func:`gzmp.config.from_dict`;
``bash`` blocks run line by line in a scratch folder (with ``examples/`` linked in), except the
ones tagged ``# ci: TAG`` on their first line, which ``.ci/run`` runs verbatim on a fresh
machine (the set-up commands and the wheel recipe).
"""

from __future__ import annotations

import os
import pathlib
import re
import shlex
import subprocess
import sys

import pytest

from gzmp import config

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

ROOT = pathlib.Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text(encoding="utf-8")


def blocks(language: str) -> list[str]:
    return re.findall(rf"```{language}\n(.*?)```", README, flags=re.S)


PYTHON = blocks("python")
TOML = blocks("toml")
BASH = [b for b in blocks("bash") if not b.startswith("# ci: ")]
CI_TAGS = [b.splitlines()[0][len("# ci: ") :] for b in blocks("bash") if b.startswith("# ci: ")]


def test_readme_has_examples_of_every_kind() -> None:
    assert len(PYTHON) >= 4 and TOML and BASH
    assert sorted(CI_TAGS) == ["setup", "wheel"]
    ci = (ROOT / ".ci" / "run").read_text()
    for tag in CI_TAGS:
        assert f"readme_block.py {tag}" in ci, tag


@pytest.mark.parametrize("index", range(len(PYTHON)))
def test_readme_python_block_runs(index: int, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(ROOT)
    exec(compile(PYTHON[index], f"README.md[python block {index}]", "exec"), {})


@pytest.mark.parametrize("index", range(len(TOML)))
def test_readme_toml_block_is_a_valid_config(index: int) -> None:
    config.from_dict(tomllib.loads(TOML[index]), source=f"README.md[toml block {index}]")


def commands(block: str) -> list[str]:
    lines = [" ".join(shlex.split(line, comments=True)) for line in block.splitlines()]
    return [line for line in lines if line]


@pytest.mark.parametrize(
    "command", [c for b in BASH for c in commands(b)], ids=lambda c: " ".join(c.split()[:3])
)
def test_readme_bash_command_runs(command: str, tmp_path: pathlib.Path) -> None:
    (tmp_path / "examples").symlink_to(ROOT / "examples")
    argv = shlex.split(command)
    assert argv[0] == "gzmp", f"README bash blocks run gzmp commands only: {command}"
    env = {**os.environ, "GZMP_NO_PROGRESS": "1"}
    proc = subprocess.run(
        [sys.executable, "-m", "gzmp", *argv[1:]], cwd=tmp_path, env=env, capture_output=True,
        text=True, timeout=600,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
