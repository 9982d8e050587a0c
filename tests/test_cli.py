"""The command line: outputs, exit codes (0 ok, 1 no result, 2 bad input) and error messages."""

from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path
from typing import Any
from unittest import mock

import pytest

from demoplan.cli import build_parser, main
from demoplan.pddl import domain_to_pddl, problem_to_pddl
from demoplan.planning import Outcome, PlanResult
from fuzz_corpus import SAM as TRAJECTORY
from fuzz_corpus import SKELETON
from fuzz_corpus import TRAJECTORY_PROBLEM as PROBLEM
from helpers import rearrangement


def learn_args(
    tmp_path: Path, out: Path, skeleton: str = SKELETON, trajectory: str | bytes = TRAJECTORY
) -> list[str]:
    """Write a skeleton, the problem and a trajectory; the `learn` command line for them."""
    (tmp_path / "skeleton.pddl").write_text(skeleton)
    (tmp_path / "p1.pddl").write_text(PROBLEM)
    traj = tmp_path / "p1.trajectory"
    if isinstance(trajectory, bytes):
        traj.write_bytes(trajectory)
    else:
        traj.write_text(trajectory)
    return ["learn", str(tmp_path / "skeleton.pddl"), str(traj), "-o", str(out)]


def files(tmp_path: Path, n: int = 3) -> tuple[Path, Path]:
    task = rearrangement(n)
    domain, problem = tmp_path / "domain.pddl", tmp_path / "problem.pddl"
    domain.write_text(domain_to_pddl(task.domain))
    problem.write_text(problem_to_pddl(task.problem, task.domain))
    return domain, problem


def run(args: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str, str]:
    code = main(args)
    out, err = capsys.readouterr()
    return code, out, err


def test_plan_prints_ipc_lines_and_says_it_validated(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    domain, problem = files(tmp_path)
    code, out, err = run(["plan", str(domain), str(problem)], capsys)
    assert code == 0 and err == ""
    lines = out.splitlines()
    assert all(line.startswith("(moveObject ") for line in lines[:-1]) and len(lines) == 5
    assert lines[-1].startswith(
        "; validated against the model: 4 step(s) reach the goal (fast-downward"
    )


def test_plan_optimal_with_another_engine(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    domain, problem = files(tmp_path)
    code, out, _ = run(
        ["plan", str(domain), str(problem), "--planner", "pyperplan-opt", "--optimal"], capsys
    )
    assert code == 0 and "; validated against the model: 4 step(s)" in out
    assert "pyperplan-opt, optimal" in out


def test_no_plan_exits_1_with_the_reason(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    domain, problem = files(tmp_path)
    problem.write_text(problem.read_text().replace("(at b0 z1)", "(at b0 z1)\n    (at b1 z1)"))
    code, out, err = run(["plan", str(domain), str(problem)], capsys)
    assert code == 1 and out == ""
    assert "no plan (unsolvable" in err and "not all of them together" in err


def test_explain_says_what_is_unreachable(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    domain, problem = files(tmp_path)
    code, out, _ = run(["explain", str(domain), str(problem)], capsys)
    assert code == 0 and "There is a plan of 4 step(s); nothing to explain." in out
    problem.write_text(problem.read_text().replace("(at b0 z1)", "(at b0 z1)\n    (held b2)"))
    code, out, _ = run(["explain", str(domain), str(problem)], capsys)
    assert code == 1
    assert out.splitlines() == [
        "'the b2 is held by the gripper' can never be made true:",
        "  - no taught action makes anything 'held' true",
    ]


def test_learn_writes_a_domain_and_uses_failed_transitions(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out_file = tmp_path / "learned.pddl"
    code, out, _ = run(learn_args(tmp_path, out_file), capsys)
    assert code == 0
    assert "read 3 transition(s) (1 failed)" in out and "learned 1 action(s) (moveObject)" in out
    learned = out_file.read_text()
    assert "(not (at ?obj ?from))" in learned and "(empty ?to)" in learned
    assert ":negative-preconditions" in learned


def test_an_action_the_skeleton_lacks_is_bad_input(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    skeleton = SKELETON.replace("moveObject", "other")
    code, _, err = run(learn_args(tmp_path, tmp_path / "out.pddl", skeleton), capsys)
    assert code == 2 and "unknown action 'moveObject'" in err and "p1.trajectory:2" in err


def test_learning_nothing_exits_1(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    only_failures = (
        "((:init (at r D) (at g A) (empty M))\n(operator: (moveObject g A D))\n"
        "(:transition_status failure)\n(:state (at r D) (at g A) (empty M))\n)\n"
    )
    out_file = tmp_path / "out.pddl"
    code, _, err = run(learn_args(tmp_path, out_file, trajectory=only_failures), capsys)
    assert code == 1 and "nothing learned" in err and not out_file.exists()


@pytest.mark.parametrize(
    ("text", "line", "expected"),
    [
        (
            "(define (domain x)\n  (:requirements :strips)\n  (:predicates (p ?x)\n  (:action a :parameters (?x)))\n",
            4,
            "unexpected",
        ),
        (
            "(define (domain x)\n  (:requirements :strips :conditional-effects)\n  (:predicates (p ?x)))\n",
            2,
            "requirement :conditional-effects is not supported",
        ),
        (
            "(define (domain x)\n  (:requirements :strips)\n  (:predicates (p ?x))\n  (:action a :parameters (?x)\n   :precondition (or (p ?x) (p ?x)) :effect (p ?x)))\n",
            5,
            "needs :disjunctive-preconditions",
        ),
        (
            "(define (domain x)\n  (:requirements :strips :typing)\n  (:types b z)\n"
            "  (:predicates (at ?b - b ?z - z)\n   (at ?b - b))\n)\n",
            5,
            "predicate 'at' is declared twice (first on line 4)",
        ),
        (
            "(define (domain x)\n  (:requirements :strips :typing)\n  (:types b z)\n"
            "  (:predicates (at ?b - b ?z - z) (empty ?z - z))\n  (:action a\n"
            "   :parameters (?o - b ?t - z)\n   ; empty ?o would be a block\n"
            "   :precondition (empty ?o)\n   :effect (at ?o ?t)))\n",
            8,
            "'?o' is a b, but 'empty' expects a z",
        ),
        (
            "(define (domain x)\n  (:requirements :strips)\n  (:predicates (p ?x))\n"
            "  (:action a :parameters (?x ?y)\n   :precondition (not (= ?x ?y)) :effect (p ?x)))\n",
            5,
            "needs :equality; add it to the domain's :requirements",
        ),
    ],
)
def test_malformed_domain_names_file_line_and_expectation(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], text: str, line: int, expected: str
) -> None:
    _, problem = files(tmp_path)
    bad = tmp_path / "bad.pddl"
    bad.write_text(text)
    code, out, err = run(["plan", str(bad), str(problem)], capsys)
    assert code == 2 and out == ""
    assert err.count("\n") == 1, err
    assert err.startswith(f"demoplan: error: {bad}:{line}: ") and expected in err


def test_goal_with_unknown_object_lists_known_ones(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    domain, problem = files(tmp_path)
    problem.write_text(problem.read_text().replace("(at b0 z1)", "(at b9 z1)"))
    code, _, err = run(["plan", str(domain), str(problem)], capsys)
    assert code == 2
    line = next(i for i, t in enumerate(problem.read_text().splitlines(), 1) if "b9" in t)
    assert f"{problem}:{line}: unknown object 'b9' in the goal; known: b0, b1, b2, z0" in err


def test_goal_with_unknown_predicate_lists_known_ones(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    domain, problem = files(tmp_path)
    problem.write_text(problem.read_text().replace("(at b0 z1)", "(on-top b0 z1)"))
    code, _, err = run(["plan", str(domain), str(problem)], capsys)
    assert (
        code == 2
        and "unknown predicate 'on-top' in the goal; known: at, clear, cube-shaped, disc-shaped, empty, held, on, roof-shaped, slab-shaped, smaller"
        in err
    )


@pytest.mark.parametrize(
    ("text", "line", "expected"),
    [
        (
            "((:init (at r D) (at g A) (empty M))\n(operator: (moveObject r D M))\n",
            1,
            "never closed",
        ),
        (
            "((:init (at r D) (at g A) (empty M))\n(operator: (moveObject r D M))\n(:state (at r M) (at q A))\n)",
            3,
            "unknown object 'q'",
        ),
        (
            "((:init (at r D))\n(operator: (moveObject r D M))\n(operator: (moveObject r M D))\n(:state)\n)",
            3,
            "two actions in a row",
        ),
        ("((:init (at r D))\n(:bogus)\n)", 2, "expected (:init ...), (:state ...)"),
        ("((:init (at r D))\n(operator: (moveObject r D))\n(:state)\n)", 2, "takes 3 argument(s)"),
    ],
)
def test_malformed_trajectory_names_file_and_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], text: str, line: int, expected: str
) -> None:
    out_file = tmp_path / "learned.pddl"
    out_file.write_text("previous result\n")
    code, _, err = run(learn_args(tmp_path, out_file, trajectory=text), capsys)
    traj = tmp_path / "p1.trajectory"
    assert code == 2 and err.count("\n") == 1, err
    assert err.startswith(f"demoplan: error: {traj}:{line}: ") and expected in err
    assert out_file.read_text() == "previous result\n"  # nothing saved is lost


def test_missing_file_and_bad_arguments_exit_2_on_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    code, _, err = run(["plan", str(tmp_path / "none.pddl"), str(tmp_path / "p.pddl")], capsys)
    assert code == 2 and "none.pddl: no such file" in err and err.count("\n") == 1
    with pytest.raises(SystemExit) as exc:
        main(["plan"])
    assert exc.value.code == 2
    assert capsys.readouterr().err.count("\n") == 1


def test_console_script_runs_the_scenarios_without_a_traceback() -> None:
    done = subprocess.run(
        [sys.executable, "-m", "demoplan.cli", "scenarios"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert done.returncode == 0, done.stderr
    assert "Scenario 4" in done.stdout
    assert "Plan: 3 step(s), validated against the model" in done.stdout
    assert "from a model of the cell" in done.stdout
    assert "Traceback" not in done.stderr
    bad = subprocess.run(
        [sys.executable, "-m", "demoplan.cli", "plan", "x.pddl", "y.pddl"],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert bad.returncode == 2 and "Traceback" not in bad.stderr and bad.stderr.count("\n") == 1


def test_a_timeout_is_no_plan_with_advice(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    domain, problem = files(tmp_path, 30)
    code, out, err = run(["plan", str(domain), str(problem), "--timeout", "0.05"], capsys)
    assert code == 1 and out == ""
    assert err == "no plan within 0.05 s (fast-downward); try a larger --timeout\n"


@pytest.mark.parametrize("value", ["-1", "nan", "inf", "soon"])
def test_a_bad_timeout_is_bad_input(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], value: str
) -> None:
    domain, problem = files(tmp_path)
    with pytest.raises(SystemExit) as exc:
        main(["plan", str(domain), str(problem), "--timeout", value])
    assert exc.value.code == 2 and capsys.readouterr().err.count("\n") == 1


def test_unwritable_outputs_are_bad_input(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    code, _, err = run(learn_args(tmp_path, tmp_path), capsys)
    assert code == 2 and "is a folder" in err and err.count("\n") == 1


def test_a_binary_trajectory_is_bad_input(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    args = learn_args(tmp_path, tmp_path / "o.pddl", trajectory=b"\xff\xfe(")
    code, _, err = run(args, capsys)
    assert code == 2 and "p1.trajectory: cannot read it" in err


def test_explain_after_a_timeout_says_so(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    domain, problem = files(tmp_path, 30)
    code, out, _ = run(["explain", str(domain), str(problem), "--timeout", "0.05"], capsys)
    assert code == 1 and "found no plan within 0.05 s; try a larger --timeout" in out


class _NoPlanner:
    name = "stand-in"

    def close(self) -> None:
        pass


def _planner_that(outcome: Outcome, seconds: float | None = None) -> Any:
    """A stand-in for `plan`: after `seconds` (or the whole timeout it is given, as a planner
    that times out does), no plan."""

    def fake_plan(task: object, planner: object, timeout: float, **options: object) -> PlanResult:
        used = timeout if seconds is None else seconds
        time.sleep(used)
        return PlanResult(outcome, None, "stand-in", used, validated=False, optimal=False)

    return fake_plan


def _slow(*args: object, **kwargs: object) -> None:
    time.sleep(30)  # an explanation or a learner that takes far longer than the --timeout


@pytest.mark.parametrize(
    ("command", "outcome", "expected"),
    [
        (
            "plan",
            Outcome.UNSOLVABLE,
            "no plan (unsolvable, stand-in, 0.10 s)\n"
            "  no time left within 1 s to say why; try a larger --timeout\n",
        ),
        (
            "explain",
            Outcome.UNSOLVABLE,
            "There is no plan (unsolvable), but no time was left within 1 s to explain why; "
            "try a larger --timeout.\n",
        ),
        (
            "explain",
            Outcome.TIMEOUT,
            "The planner found no plan within 1 s; try a larger --timeout (no time was left to "
            "explain why).\n",
        ),
    ],
)
def test_the_timeout_bounds_the_explanation_after_the_planner(
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    command: str,
    outcome: Outcome,
    expected: str,
) -> None:
    domain, problem = files(tmp_path)
    planner = _planner_that(outcome, None if outcome is Outcome.TIMEOUT else 0.1)
    started = time.monotonic()
    with (
        mock.patch("demoplan.planning.make_planner", lambda name="": _NoPlanner()),
        mock.patch("demoplan.cli.files.plan", planner),
        mock.patch("demoplan.diagnosis.explain", _slow),
    ):
        code, out, err = run([command, str(domain), str(problem), "--timeout", "1"], capsys)
    assert time.monotonic() - started < 5  # not the 30 s the explanation would take
    assert code == 1
    assert (err if command == "plan" else out) == expected


@pytest.mark.parametrize(
    "slow_part", ["demoplan.cli.files.read_demonstrations", "demoplan.induction.learn_domain"]
)
def test_the_timeout_of_learn_bounds_reading_and_learning(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], slow_part: str
) -> None:
    out_file = tmp_path / "learned.pddl"
    out_file.write_text("previous result\n")
    started = time.monotonic()
    with mock.patch(slow_part, _slow):
        code, out, err = run([*learn_args(tmp_path, out_file), "--timeout", "0.5"], capsys)
    assert time.monotonic() - started < 5
    assert code == 1 and out == ""
    assert (
        err == "no result within 0.5 s: reading and learning took longer; try a larger --timeout\n"
    )
    assert out_file.read_text() == "previous result\n"


def test_learn_has_a_generous_timeout_by_default(tmp_path: Path) -> None:
    args = build_parser().parse_args(learn_args(tmp_path, tmp_path / "o.pddl"))
    assert args.timeout == 600
