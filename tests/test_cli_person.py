"""A person's session through the command line alone: teach, fail, fix, save, and command the
robot in the work cell from a new process."""

from __future__ import annotations

import json
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

from demoplan.cli import main

pytestmark = pytest.mark.slow
EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
BLUE_ON_D = str(EXAMPLES / "blue-on-d.toml")
SWAP = str(EXAMPLES / "blue-on-a-red-on-d.toml")


def run(args: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str, str]:
    code = main(args)
    out, err = capsys.readouterr()
    return code, out, err


def suggested(out: str, flag: str) -> list[str]:
    """The `demoplan actions edit` line printed with `flag`, as arguments for `main`."""
    lines = [line.strip() for line in out.splitlines() if line.strip().startswith("demoplan ")]
    found = [shlex.split(line)[1:] for line in lines if f" {flag} " in line]
    assert found, f"no suggestion with {flag} in:\n{out}"
    return found[0]


def test_a_session_through_the_command_line_alone(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    library = ["--library", str(tmp_path / "library")]
    code, out, _ = run(
        ["teach", "moveObject", "--block", "red_block", "--to", "A", *library], capsys
    )
    assert code == 0
    assert "needs: 'the red block is on zone D'" in out and "Saved: moveObject" in out

    # A blue block: no plan, and the exact command that generalises the block.
    code, out, _ = run(
        ["do", "the blue block is on zone A", "--scene", BLUE_ON_D, *library], capsys
    )
    assert code == 1 and "can never be made true" in out
    generalise = suggested(out, "--generalise")
    assert generalise == ["actions", "edit", "moveObject", "--generalise", "obj", *library]
    assert run(generalise, capsys)[0] == 0
    code, out, _ = run(
        ["actions", "edit", "moveObject", "--generalise", "from", "--generalise", "to", *library],
        capsys,
    )
    assert code == 0 and "needs: 'the block is on zone ?from'" in out

    # The proposals offer the condition the paper's users could not phrase.
    code, out, _ = run(["actions", "show", "moveObject", *library], capsys)
    assert code == 0
    assert any(
        line.split() == ["zone", "?to", "is", "empty", "every"] for line in out.splitlines()
    ), out

    # Red onto the occupied zone A: it lands on the blue block, and the robot says why.
    code, out, _ = run(["do", "the red block is on zone A", "--scene", SWAP, *library], capsys)
    assert code == 1
    assert "unexpected: the red block is on the blue block" in out
    add = suggested(out, "--add")
    assert add == ["actions", "edit", "moveObject", "--add", "zone ?to is empty", *library]
    effects = [suggested(out, "--add-effect")]
    effects += [
        shlex.split(line.strip())[1:]
        for line in out.splitlines()
        if "--add-effect 'zone ?to is not empty'" in line
    ]
    for edit in [add, *effects]:
        code, out, err = run(edit, capsys)
        assert code == 0, err
    assert "zone ?from is empty" in out and "zone ?to is not empty" in out

    # A new process finds the saved action and swaps the blocks in three validated steps.
    done = subprocess.run(
        [sys.executable, "-m", "demoplan.cli", "do",
         "the red block is on zone A and the blue block is on zone D", "--scene", SWAP, *library],
        capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert done.returncode == 0, done.stdout + done.stderr
    assert "Plan: 3 step(s), validated against the model" in done.stdout
    assert done.stdout.count("Executing (moveObject") == 3
    assert "the goal is reached" in done.stdout and "Traceback" not in done.stderr
    action = json.loads((tmp_path / "library/actions/moveObject/action.json").read_text())
    assert len(action["executions"]) >= 3  # the steps it saw work are kept as evidence


def test_listing_exporting_undoing_and_removing(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    library = ["--library", str(tmp_path)]
    assert (
        run(["teach", "moveObject", "--block", "red_block", "--to", "A", *library], capsys)[0] == 0
    )
    assert (
        run(["actions", "edit", "moveObject", "--add", "zone A is empty", *library], capsys)[0] == 0
    )
    code, out, _ = run(["actions", *library], capsys)
    assert code == 0 and "needs: 'the red block is on zone D'; 'zone A is empty'" in out
    code, out, _ = run(["actions", "undo", "moveObject", *library], capsys)
    assert code == 0 and "undid: add the condition 'zone A is empty'" in out
    code, out, _ = run(["actions", "redo", "moveObject", *library], capsys)
    assert code == 0 and "redid: add the condition 'zone A is empty'" in out
    domain = tmp_path / "domain.pddl"
    assert run(["actions", "export", "-o", str(domain), *library], capsys)[0] == 0
    assert "(:action moveObject" in domain.read_text() and "(empty A)" in domain.read_text()
    code, out, _ = run(
        ["do", "the red block is on zone A", "--dry-run", "--scene", SWAP, *library], capsys
    )
    assert code == 1 and "moveObject needs 'zone A is empty'" in out
    assert run(["actions", "remove", "moveObject", *library], capsys)[0] == 0
    code, out, _ = run(["actions", *library], capsys)
    assert code == 0 and "no action taught yet" in out


def test_a_persons_mistakes_get_one_line_and_exit_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    library = ["--library", str(tmp_path)]
    code, _, err = run(["do", "the red block is on zone A", *library], capsys)
    assert code == 2 and "no action taught yet" in err and err.count("\n") == 1
    run(["teach", "moveObject", "--block", "red_block", "--to", "A", *library], capsys)
    code, _, err = run(
        ["actions", "edit", "moveObject", "--add", "zone A is emty", *library], capsys
    )
    assert code == 2 and "did you mean 'zone A is empty'" in err and err.count("\n") == 1
    code, _, err = run(["actions", "show", "moveObjekt", *library], capsys)
    assert code == 2 and "unknown action 'moveObjekt'" in err and "known: moveObject" in err
    code, _, err = run(["do", "the red block is on zone Q", "--dry-run", *library], capsys)
    assert code == 2 and "cannot read 'the red block is on zone Q'" in err
    code, _, err = run(["teach", "moveObject", *library], capsys)
    assert code == 2 and "--block NAME --to ZONE" in err
    # A hand-broken file is reported with its line; the other actions still list.
    run(["teach", "other", "--block", "red_block", "--to", "M", *library], capsys)
    path = tmp_path / "actions" / "moveObject" / "action.json"
    path.write_text(path.read_text().replace('"changed"', '"sometimes"'))
    code, out, err = run(["actions", *library], capsys)
    assert code == 0 and out.startswith("other (") and f"warning: {path}:" in err
    code, _, err = run(["actions", "show", "moveObject", *library], capsys)
    assert code == 2 and f"{path}:" in err and "policy" in err


def test_recordings_are_demonstrations_wherever_one_is_accepted(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    recording = tmp_path / "demo.npz"
    code, out, _ = run(
        ["demonstrate", "--block", "red_block", "--to", "A", "-o", str(recording)], capsys
    )
    assert code == 0 and "segmented: (moveObject red_block D A)" in out
    code, out, _ = run(
        ["teach", "moveObject", "--recording", str(recording), "--library", str(tmp_path)], capsys
    )
    assert code == 0 and "needs: 'the red block is on zone D'" in out
    skeleton = tmp_path / "skeleton.pddl"
    skeleton.write_text(
        "(define (domain cell) (:requirements :strips :typing :negative-preconditions)\n"
        "  (:types block zone) (:predicates (at ?b - block ?z - zone) (empty ?z - zone))\n"
        "  (:action moveObject :parameters (?obj - block ?from - zone ?to - zone)))\n"
    )
    learned = tmp_path / "learned.pddl"
    code, out, _ = run(["learn", str(skeleton), str(recording), "-o", str(learned)], capsys)
    assert code == 0 and "read 1 transition(s)" in out
    assert "(at ?obj ?to)" in learned.read_text()
