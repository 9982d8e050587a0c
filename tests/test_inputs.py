"""Reading input files: deep nesting, numbers, case, size, lines, and what the CLI says.

Each test is about one way a careful user or a fuzzer broke the readers; each fails on a
reader that recurses, searches the text for lines, compares names by case, lets nan through,
or rebuilds its lookup tables per atom.
"""

from __future__ import annotations

import os
import stat
import subprocess
import sys
import time
from pathlib import Path
from unittest import mock

import pytest

import ipc_corpus as corpus
from demoplan.cli import main
from demoplan.errors import InputError
from demoplan.files import write_atomically
from demoplan.pddl import read_domain, read_domain_text, read_problem_text, read_task
from demoplan.pddl import reader as pddl_reader
from demoplan.pddl.trajectories import read_trajectory
from demoplan.scene import Block, Scene, Zone, parse_scene
from demoplan.scene.model import SceneError
from demoplan.world import Atom, pos
from fuzz_corpus import (
    DOMAIN,
    IPC_BLOCKS_DOMAIN,
    IPC_BLOCKS_PROBLEM,
    PROBLEM,
    SCENE,
    SKELETON,
    TRAJECTORY_PROBLEM,
)


def run(args: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str, str]:
    code = main(args)
    out, err = capsys.readouterr()
    return code, out, err


def write(directory: Path, name: str, text: str) -> Path:
    path = directory / name
    path.write_text(text)
    return path


def error_of(call: object, *args: object) -> InputError:
    with pytest.raises(InputError) as caught:
        call(*args)  # type: ignore[operator]
    return caught.value


def line_with(text: str, needle: str) -> int:
    return next(i for i, t in enumerate(text.splitlines(), 1) if needle in t)


# --- 1. deep nesting and big numbers -------------------------------------------------------------


def test_a_goal_of_500_nested_ands_is_a_conjunction() -> None:
    head = PROBLEM[: PROBLEM.index("(:goal")]
    text = head + "(:goal " + "(and " * 500 + "(at b0 z1) (at b1 z2)" + ")" * 500 + "))\n"
    problem = read_problem_text(text, domain=read_domain_text(DOMAIN))
    assert problem.goal == (pos("at", "b0", "z1"), pos("at", "b1", "z2"))


def test_nesting_10000_deep_is_refused_on_its_line_without_recursion() -> None:
    text = PROBLEM.replace("(at b0 z1)", "(not " * 10_000 + "(at b0 z1)" + ")" * 10_000)
    error = error_of(read_problem_text, text, "deep.pddl")
    assert error.line == line_with(text, "(not (not")
    assert "only a conjunction of literals" in error.detail


def test_a_transition_status_nested_1000_deep_reads(tmp_path: Path) -> None:
    write(tmp_path, "p1.pddl", TRAJECTORY_PROBLEM)
    status = "(:transition_status " + "(" * 1000 + "failure" + ")" * 1000 + ")"
    text = (
        "((:init (at r D) (at g A) (empty M))\n(operator: (moveObject g A M))\n"
        f"{status}\n(:state (at r D) (at g A) (empty M))\n)\n"
    )
    (demo,) = read_trajectory(write(tmp_path, "p1.trajectory", text), read_domain_text(SKELETON))
    assert not demo.succeeded


@pytest.mark.parametrize(
    ("change", "line_text", "message"),
    [
        (("fovy = 45", "fovy = " + "[" * 500 + "1" + "]" * 500), "fovy = [[[", "nested more"),
        (("fovy = 45", "fovy = " + "1" * 401), "fovy = 111", "a number of 401 digits"),
        (("fovy = 45", "fovy = 45\nwidth = inf"), "width = inf", "camera width must be a whole"),
        (("fovy = 45", "fovy = 1e309"), "fovy = 1e309", "must be a finite number, got inf"),
    ],
)
def test_deep_arrays_and_extreme_numbers_in_a_scene_are_refused_on_their_line(
    change: tuple[str, str], line_text: str, message: str
) -> None:
    text = SCENE.replace(*change, 1)
    error = error_of(parse_scene, text, "scene.toml")
    assert message in error.detail and error.line == line_with(text, line_text)


# --- 2. non-finite and out-of-range numbers in scenes --------------------------------------------


@pytest.mark.parametrize(
    ("change", "line_text", "message"),
    [
        (("height = 0.75", "height = nan"), "height = nan", "table height must be a finite"),
        (
            ('colour = "red"', 'colour = "red"\nyaw = inf'),
            "yaw = inf",
            "block yaw must be a finite number, got inf (at blocks[0].yaw)",
        ),
        (
            ("pos = [1.20, -0.35, 1.60]", "pos = [1.20, nan, 1.60]"),
            "pos = [1.20, nan",
            "camera pos must be a finite number, got nan (at cameras[0].pos[1])",
        ),
        (("height = 0.75", "height = 0.55"), "height = 0.55", "within 0.70–0.76 m"),
        (("height = 0.75", "height = 0.95"), "height = 0.95", "out of the arm's reach"),
        (
            ('colour = "blue"', 'colour = "blue"\noffset = [0.01, -inf]'),
            "offset = ",
            "block offset must be a finite number",
        ),
        (("fovy = 65", "fovy = 65\nwidth = 16.5"), "width = 16.5", "must be a whole number"),
        (("fovy = 45", "fovy = true"), "fovy = true", "camera fovy must be a number, got True"),
    ],
)
def test_scene_numbers_must_be_finite_and_in_range(
    change: tuple[str, str], line_text: str, message: str
) -> None:
    text = SCENE.replace(*change, 1)
    assert text != SCENE
    error = error_of(parse_scene, text, "scene.toml")
    assert message in error.detail, error.detail
    assert error.line == line_with(text, line_text), (error.line, error.detail)


def test_a_scene_built_in_code_is_checked_too() -> None:
    with pytest.raises(SceneError) as error:
        Scene((Zone("A", 0.62, float("nan")),))
    assert error.value.where == ("zones", 0, "y")
    paper = parse_scene(SCENE)
    with pytest.raises(SceneError, match="yaw must be a finite number"):
        paper.with_blocks(Block("red", zone="A", yaw=float("inf")))


def test_scene_keys_are_reported_with_their_path() -> None:
    text = SCENE.replace('name = "wrist"', 'name = "wrist"\nzoom = 2', 1)
    error = error_of(parse_scene, text, "scene.toml")
    assert error.line == line_with(text, "zoom = 2")
    assert error.detail.startswith("unknown key 'zoom' in [cameras]; expected one of fovy,")
    assert error.detail.endswith("(at cameras[1].zoom)")
    missing = SCENE.replace('name = "M"\n', "", 1)
    error = error_of(parse_scene, missing, "scene.toml")
    assert "each zone needs a 'name' (at zones[2].name)" in error.detail


# --- 3. PDDL is case-insensitive -------------------------------------------------------------------


def test_a_verbatim_ipc_2000_problem_in_upper_case_reads_in_the_domains_spelling(
    tmp_path: Path,
) -> None:
    domain = write(
        tmp_path,
        "domain.pddl",
        IPC_BLOCKS_DOMAIN,
    )
    problem = write(tmp_path, "p.pddl", IPC_BLOCKS_PROBLEM)
    task = read_task(domain, problem)
    assert pos("on", "D", "C") in task.problem.goal  # the domain's predicate, the objects' own
    assert {a.predicate for a in task.problem.init} == {"clear", "ontable", "handempty"}
    assert task.problem.domain == "BLOCKS"  # `(:domain BLOCKS)`: the domain's own spelling


def test_the_ipc_problem_plans(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    domain = write(
        tmp_path,
        "domain.pddl",
        IPC_BLOCKS_DOMAIN,
    )
    problem = write(tmp_path, "p.pddl", IPC_BLOCKS_PROBLEM)
    code, out, err = run(["plan", str(domain), str(problem)], capsys)
    assert code == 0, err
    assert out.splitlines()[-1].startswith("; validated against the model: 6 step(s)")


def test_keywords_and_names_in_a_domain_ignore_case() -> None:
    text = (
        "(DEFINE (DOMAIN Cell) (:REQUIREMENTS :STRIPS :Typing)\n"
        "  (:TYPES Block Zone)\n"
        "  (:PREDICATES (At ?b - Block ?z - Zone) (Empty ?z - ZONE))\n"
        "  (:ACTION Move :PARAMETERS (?B - block ?From - zone ?To - zone)\n"
        "   :PRECONDITION (AND (at ?b ?from) (EMPTY ?TO))\n"
        "   :EFFECT (AND (at ?b ?to) (NOT (at ?B ?FROM)))))\n"
    )
    domain = read_domain_text(text)
    (op,) = domain.operators
    assert [p.name for p in op.params] == ["B", "From", "To"]
    assert pos("At", "?B", "?From") in op.preconditions
    assert pos("Empty", "?To") in op.preconditions
    assert set(domain.vocabulary.types) == {"Block", "Zone"}
    with pytest.raises(InputError, match="predicate 'at' is declared twice"):
        read_domain_text(text.replace("(Empty ?z - ZONE)", "(Empty ?z - ZONE) (at ?z - zone)"))


# --- 4. size and time --------------------------------------------------------------------------------


def _big_problem(atoms: int) -> str:
    zones = " ".join(f"z{i}" for i in range(atoms))
    init = "\n".join(f"    (empty z{i})" for i in range(atoms))
    return (
        f"(define (problem big) (:domain rearrange)\n  (:objects b0 - block {zones} - zone)\n"
        f"  (:init\n{init}\n  )\n  (:goal (at b0 z1)))\n"
    )


def test_reading_is_linear_in_the_size_of_the_problem(tmp_path: Path) -> None:
    domain = write(tmp_path, "domain.pddl", DOMAIN)
    seconds = []
    for atoms in (20_000, 80_000):
        problem = write(tmp_path, f"p{atoms}.pddl", _big_problem(atoms))
        started = time.process_time()
        task = read_task(domain, problem)
        seconds.append(time.process_time() - started)
        assert len(task.problem.init) == atoms
    # Four times the size: about four times the time (a quadratic reader takes sixteen).
    assert seconds[1] < 8 * seconds[0] + 0.2, seconds
    assert seconds[1] < 5.0, seconds  # ~1.5 MB; the reader this replaced took over a minute


def _big_domain(actions: int) -> str:
    """A domain of `actions` actions, each with variables of its own (no literal repeats)."""
    body = "".join(
        f"  (:action move{i} :parameters (?b{i} - block ?from{i} ?to{i} - zone)\n"
        f"    :precondition (and (at ?b{i} ?from{i}) (empty ?to{i}))\n"
        f"    :effect (and (not (at ?b{i} ?from{i})) (at ?b{i} ?to{i}) (empty ?from{i})\n"
        f"                 (not (empty ?to{i}))))\n"
        for i in range(actions)
    )
    return (
        "(define (domain many)\n  (:requirements :strips :typing :negative-preconditions)\n"
        "  (:types block zone)\n  (:predicates (at ?b - block ?z - zone) (empty ?z - zone))\n"
        f"{body})\n"
    )


def test_reading_is_linear_in_the_size_of_the_domain(tmp_path: Path) -> None:
    seconds = []
    for actions in (1_000, 4_000):
        domain = write(tmp_path, f"d{actions}.pddl", _big_domain(actions))
        started = time.process_time()
        read = read_domain(domain)
        seconds.append(time.process_time() - started)
        assert len(read.operators) == actions
    assert seconds[1] < 8 * seconds[0] + 0.2, seconds
    assert seconds[1] < 5.0, seconds  # ~1 MB


def test_files_past_the_size_limit_are_refused_with_the_limit(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    domain = write(tmp_path, "domain.pddl", DOMAIN)
    problem = write(tmp_path, "problem.pddl", _big_problem(2_000))
    with mock.patch.object(pddl_reader, "MAX_PROBLEM_BYTES", 10_000):
        code, _, err = run(["plan", str(domain), str(problem)], capsys)
    assert code == 2 and err.count("\n") == 1
    assert f"{problem}: is larger than 10000 bytes, the most demoplan reads for a problem" in err


def test_the_timeout_bounds_reading(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    domain = write(tmp_path, "domain.pddl", DOMAIN)
    problem = write(tmp_path, "problem.pddl", PROBLEM)

    def slow_read(*args: object) -> None:
        while True:  # a reader that never ends
            time.sleep(0.01)

    started = time.monotonic()
    with mock.patch("demoplan.pddl.read_task", slow_read):
        code, out, err = run(["plan", str(domain), str(problem), "--timeout", "0.3"], capsys)
    assert time.monotonic() - started < 3
    assert code == 1 and out == ""
    assert err == "no result within 0.3 s: reading the input took longer; try a larger --timeout\n"


# --- 5. lines ------------------------------------------------------------------------------------------


def test_one_character_names_get_their_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    skeleton = write(tmp_path, "skeleton.pddl", SKELETON)
    text = TRAJECTORY_PROBLEM.replace(
        "(:goal (and (at r M))))", "(:goal (and (at r M)\n   (at r q))))"
    )
    problem = write(tmp_path, "p.pddl", text)
    code, _, err = run(["plan", str(skeleton), str(problem)], capsys)
    assert code == 2
    assert (
        err
        == f"demoplan: error: {problem}:5: unknown object 'q' in the goal; known: A, D, M, g, r\n"
    )


@pytest.mark.parametrize(
    ("change", "line", "message"),
    [
        (("(empty M)", "(empty Q)"), 3, "unknown object 'Q' in the initial state"),
        (("A D M - zone", "A D\n  M - zon"), 3, "unknown type 'zon' in object 'A'"),
        (("(at g A)", "(at A g)"), 3, "'A' is a zone, but 'at' expects a block"),
    ],
)
def test_errors_in_a_trajectorys_problem_keep_their_line(
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    change: tuple[str, str],
    line: int,
    message: str,
) -> None:
    skeleton = write(tmp_path, "skeleton.pddl", SKELETON)
    problem = write(tmp_path, "p1.pddl", TRAJECTORY_PROBLEM.replace(*change))
    trajectory = write(tmp_path, "p1.trajectory", "((:init (at r D))\n)\n")
    code, _, err = run(
        ["learn", str(skeleton), str(trajectory), "-o", str(tmp_path / "o.pddl")], capsys
    )
    assert code == 2 and err.startswith(f"demoplan: error: {problem}:{line}: ") and message in err


def test_messages_name_the_same_object_whatever_the_hash_seed(tmp_path: Path) -> None:
    """Two unknown objects: the first in the file is named, in every process."""
    domain = write(tmp_path, "domain.pddl", DOMAIN)
    problem = write(
        tmp_path,
        "p.pddl",
        PROBLEM.replace("(at b1 z1)", "(at q1 z1)").replace("(at b2 z2)", "(at q2 z2)"),
    )
    messages = set()
    for seed in ("1", "2", "3", "4"):
        done = subprocess.run(
            [sys.executable, "-c", "import sys; from demoplan.pddl import read_task\n"
             "try: read_task(sys.argv[1], sys.argv[2])\nexcept Exception as e: print(e)",
             str(domain), str(problem)],
            capture_output=True, text=True, timeout=60,
            env={**os.environ, "PYTHONHASHSEED": seed},
        )  # fmt: skip
        messages.add(done.stdout)
    assert len(messages) == 1, messages
    line = line_with(problem.read_text(), "q1")
    assert f"{problem}:{line}: unknown object 'q1' in the initial state" in messages.pop()


@pytest.mark.parametrize("literal", ["(not ())", "()", "(not (and))", "(and (not))", "(= ?obj)"])
def test_empty_and_malformed_literals_are_refused_on_their_line(literal: str) -> None:
    text = DOMAIN.replace("(empty ?to))", f"(empty ?to)\n      {literal})", 1)
    if literal == "()":  # the empty formula is allowed: an empty conjunction
        read_domain_text(text)
        return
    error = error_of(read_domain_text, text.replace(":typing", ":typing :equality"), "d.pddl")
    assert error.line == line_with(text, literal)


def test_a_missing_parenthesis_is_found_where_it_is_missing() -> None:
    text = DOMAIN.replace("(empty ?to))", "(empty ?to)", 1)  # the precondition is left open
    error = error_of(read_domain_text, text, "d.pddl")
    assert error.line == line_with(text, ":effect")
    assert "is a ')' missing before it?" in error.detail


# --- 6. the command's answers ---------------------------------------------------------------------


def _learn(tmp_path: Path, trajectory: str, out: Path) -> list[str]:
    skeleton = write(tmp_path, "skeleton.pddl", SKELETON)
    write(tmp_path, "p1.pddl", TRAJECTORY_PROBLEM)
    traj = write(tmp_path, "p1.trajectory", trajectory)
    return ["learn", str(skeleton), str(traj), "-o", str(out)]


MOVE = "((:init (at r D) (at g A) (empty M))\n(operator: (moveObject r D M))\n(:state (at r M) (at g A) (empty D))\n)\n"


def test_an_output_below_a_file_names_the_file(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    blocker = write(tmp_path, "hostname", "x\n")
    code, _, err = run(_learn(tmp_path, MOVE, blocker / "x.pddl"), capsys)
    assert code == 2
    assert err.endswith(f"cannot write here: {blocker} is a file, not a folder\n")
    assert blocker.read_text() == "x\n"


def test_written_files_keep_their_mode_and_new_ones_follow_the_umask(tmp_path: Path) -> None:
    existing = write(tmp_path, "existing.pddl", "old\n")
    existing.chmod(0o644)
    write_atomically(existing, "new\n")
    assert stat.S_IMODE(existing.stat().st_mode) == 0o644 and existing.read_text() == "new\n"
    previous = os.umask(0o027)
    try:
        fresh = write_atomically(tmp_path / "fresh.pddl", "x\n")
    finally:
        os.umask(previous)
    assert stat.S_IMODE(fresh.stat().st_mode) == 0o640
    assert sorted(p.name for p in tmp_path.iterdir()) == ["existing.pddl", "fresh.pddl"]


def test_a_contradictory_goal_is_said_to_contradict_itself(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    domain = write(tmp_path, "domain.pddl", DOMAIN)
    problem = write(
        tmp_path, "p.pddl", PROBLEM.replace("(at b2 z0)", "(at b2 z0)\n    (not (at b0 z1))")
    )
    code, out, err = run(["plan", str(domain), str(problem)], capsys)
    assert code == 2 and out == ""
    assert f"{problem}:14: the goal contradicts itself" in err and "(at b0 z1) on line 11" in err
    equal = PROBLEM.replace("(at b2 z0)", "(at b2 z0)\n    (= b0 b1)")
    error = error_of(
        read_problem_text, equal.replace("rearrange)", "rearrange) (:requirements :equality)", 1)
    )
    assert "the goal can never hold: (= b0 b1)" in error.detail


def test_a_demonstration_where_nothing_changed_learns_nothing(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    unchanged = MOVE.replace(
        "(:state (at r M) (at g A) (empty D))", "(:state (at r D) (at g A) (empty M))"
    )
    out = tmp_path / "learned.pddl"
    code, _, err = run(_learn(tmp_path, unchanged, out), capsys)
    assert code == 1 and not out.exists()
    assert "nothing learned: moveObject: its effects came out empty: nothing changed in 1" in err


# --- 11. trajectories read each atom once ------------------------------------------------------------


def test_each_distinct_atom_of_a_trajectory_is_made_once(tmp_path: Path) -> None:
    import random

    walks = corpus.walks("logistics", random.Random("once"), 1, 60)
    (path,) = corpus.write_walks(tmp_path, walks, "sam")
    walk = walks[0]
    distinct = {a for t in walk.transitions for a in t.pre | t.post}
    made = []

    def counting(*args: object) -> object:
        made.append(args)
        return Atom(*args)  # type: ignore[arg-type]

    with mock.patch.object(pddl_reader, "Atom", counting):
        demos = read_trajectory(path, corpus.skeleton("logistics"))
    assert len(demos) == 60
    problem = walk.task.problem
    assert len(made) <= len(distinct) + len(problem.init) + len(problem.goal)
    shared = {id(a) for d in demos for a in d.pre | d.post}
    assert len(shared) == len(distinct)  # every state holds the same atom objects


def test_reading_ten_trajectories_is_fast(tmp_path: Path) -> None:
    import random

    walks = corpus.walks("logistics", random.Random("fast"), 10, 60, cities=3, packages=6)
    paths = corpus.write_walks(tmp_path, walks, "sam")
    started = time.process_time()
    demos = [d for p in paths for d in read_trajectory(p, corpus.skeleton("logistics"))]
    assert len(demos) == 600
    assert time.process_time() - started < 1.5
