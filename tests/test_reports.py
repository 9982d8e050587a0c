"""Output paths refused before work starts, and reports replaced without a window of loss."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from demoplan.cli import main
from demoplan.errors import InputError
from demoplan.files import check_writable
from demoplan.study import workcell


def dead_pid() -> int:
    child = subprocess.Popen([sys.executable, "-c", "pass"])
    child.wait()
    return child.pid


def test_a_crash_between_the_renames_leaves_the_old_report_which_comes_back(
    tmp_path: Path,
) -> None:
    report = tmp_path / "report"
    # A run killed after setting the old report aside and before moving the new one in ...
    aside = tmp_path / f".report.{dead_pid()}.old"
    aside.mkdir()
    (aside / "report.md").write_text("the earlier report")
    # ... and one killed while staging.
    staging = tmp_path / f".report.{dead_pid()}.x1y2"
    (staging / "frames").mkdir(parents=True)
    # A staging folder of a process that is alive is left alone.
    alive = tmp_path / f".report.{os.getppid()}.busy"
    alive.mkdir()
    workcell._recover(report)
    assert (report / "report.md").read_text() == "the earlier report"
    assert not aside.exists() and not staging.exists() and alive.exists()


def test_switching_in_replaces_the_old_report_whole(tmp_path: Path) -> None:
    report = tmp_path / "report"
    report.mkdir()
    (report / "old.png").write_bytes(b"old")
    new = tmp_path / ".report.1.new"
    new.mkdir()
    (new / "report.md").write_text("new")
    workcell._switch_in(new, report)
    assert sorted(p.name for p in report.iterdir()) == ["report.md"]
    assert [p.name for p in tmp_path.iterdir()] == ["report"]


@pytest.mark.parametrize(
    ("args", "expected"),
    [
        (["study", "--report", "/etc/hostname/report"], "/etc/hostname is a file"),
        (["cell", "--render", "/etc/hostname/x.png"], "/etc/hostname is a file"),
        (["demonstrate", "--block", "red_block", "--to", "A", "-o", "/etc/hostname/x.npz"],
         "/etc/hostname is a file"),
    ],
)  # fmt: skip
def test_outputs_that_cannot_be_written_are_refused_at_once(
    args: list[str], expected: str, capsys: pytest.CaptureFixture[str]
) -> None:
    code = main(args)
    out, err = capsys.readouterr()
    assert code == 2 and expected in err and err.count("\n") == 1
    assert "building the work cell" not in out  # refused before any simulation started


def test_check_writable_makes_the_folder_and_refuses_a_folder(tmp_path: Path) -> None:
    assert check_writable(tmp_path / "a" / "b" / "x.png", "image").parent.is_dir()
    with pytest.raises(InputError, match="is a folder"):
        check_writable(tmp_path, "image")
