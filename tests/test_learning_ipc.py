"""Learning the standard planning domains back from random-walk trajectories.

For each corpus domain (tests/data/ipc): random solvable problems, random walks under the true
domain, written as SAM and AMLGym trajectory files, read against the skeleton (types,
predicates, parameters only) and learned with the conservative policy. The learned domain must
have exactly the true effects, at least the true preconditions, and plan correctly for the
truth.
"""

from __future__ import annotations

import dataclasses
import random
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import ipc_corpus as corpus
from demoplan.induction import Demonstration, LearnedDomain, Policy, learn_domain
from demoplan.pddl import read_domain
from demoplan.pddl.trajectories import read_trajectory
from demoplan.planning import Planner, plan
from demoplan.world import Domain, Literal, Problem, State, Task, neg, pos, simulate

DOMAINS = corpus.DOMAINS
#: Problems and steps per domain: enough for every domain to converge with these seeds.
PROBLEMS, STEPS = 3, 60

#: Preconditions the conservative learner adds to the true ones, because they hold in every
#: reachable state where the action applies. Domains not listed are learned exactly.
EXTRA_PRECONDITIONS: dict[str, dict[str, set[Literal]]] = {
    # A disc always lies on something larger: a peg or a larger disc.
    "hanoi": {"move": {pos("smaller", "?from", "?disc")}},
}

#: Negative preconditions learned when the skeleton declares :negative-preconditions
#: (and `=` ones with :equality), for the cell.
CELL_NEGATIVE = {neg("at", "?obj", "?to"), neg("empty", "?from")}
CELL_INEQUALITY = neg("=", "?from", "?to")


@dataclasses.dataclass(frozen=True)
class Run:
    name: str
    walks: list[corpus.Walk]
    sam: list[Path]
    amlgym: list[Path]
    sam_demos: list[Demonstration]
    amlgym_demos: list[Demonstration]
    learned: LearnedDomain

    @property
    def truth(self) -> Domain:
        return corpus.true_domain(self.name)

    @property
    def skeleton(self) -> Domain:
        return corpus.skeleton(self.name)


def _read(paths: list[Path], skeleton: Domain) -> list[Demonstration]:
    return [d for p in paths for d in read_trajectory(p, skeleton)]


@pytest.fixture(scope="module", params=DOMAINS)
def run(request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory) -> Run:
    name = request.param
    walks = corpus.walks(name, random.Random(f"learn-{name}"), PROBLEMS, STEPS)
    directory = tmp_path_factory.mktemp(name)
    sam = corpus.write_walks(directory / "sam", walks, "sam")
    amlgym = corpus.write_walks(directory / "amlgym", walks, "amlgym")
    skeleton = corpus.skeleton(name)
    sam_demos = _read(sam, skeleton)
    return Run(
        name,
        walks,
        sam,
        amlgym,
        sam_demos,
        _read(amlgym, skeleton),
        learn_domain(skeleton, sam_demos),
    )


# --- the corpus itself -------------------------------------------------------------------------


@pytest.mark.parametrize("name", DOMAINS)
def test_skeleton_matches_the_true_domain(name: str) -> None:
    truth, skeleton = corpus.true_domain(name), corpus.skeleton(name)
    assert skeleton.name == truth.name
    assert skeleton.vocabulary == truth.vocabulary
    assert skeleton.constants == truth.constants
    assert {o.name: o.params for o in skeleton.operators} == {
        o.name: o.params for o in truth.operators
    }
    assert all(not (o.preconditions or o.add or o.delete) for o in skeleton.operators)
    assert skeleton.declared_requirements <= {"strips", "typing"}
    assert truth.declared_requirements == skeleton.declared_requirements


@pytest.mark.parametrize("name", DOMAINS)
def test_random_walks_replay_on_the_true_domain(name: str) -> None:
    rng = random.Random(f"replay-{name}")
    for walk in corpus.walks(name, rng, 2, 30, failures=0.3):
        steps = [(t.action.name, t.action.args) for t in walk.successes]
        states = simulate(walk.task, steps)
        assert states == [walk.init, *(t.post for t in walk.successes)]
        assert all(not t.action.applicable(t.pre) for t in walk.failures)
        assert len(walk.successes) == 30  # no corpus domain has dead ends


# --- (a) effects, (b) preconditions ------------------------------------------------------------


def test_every_action_is_learned(run: Run) -> None:
    assert run.learned.unlearned == ()
    assert [o.name for o in run.learned.domain.operators] == [
        o.name for o in run.skeleton.operators
    ]


def test_learned_effects_are_the_true_ones(run: Run) -> None:
    for op in run.learned.domain.operators:
        truth = run.truth.operator(op.name)
        assert op.params == truth.params
        assert op.add == truth.add, op.name
        assert op.delete == truth.delete, op.name


def test_learned_preconditions_are_the_true_ones_and_the_named_extras(run: Run) -> None:
    extras = EXTRA_PRECONDITIONS.get(run.name, {})
    for op in run.learned.domain.operators:
        truth = run.truth.operator(op.name)
        assert truth.preconditions <= op.preconditions, op.name  # safe
        assert op.preconditions == truth.preconditions | extras.get(op.name, set()), op.name


def test_extra_preconditions_hold_wherever_the_true_action_applies(run: Run) -> None:
    """The named extras are invariants of the walks: they never block a true transition."""
    extras = EXTRA_PRECONDITIONS.get(run.name, {})
    for walk in run.walks:
        for t in walk.successes:
            op = run.truth.operator(t.action.name)
            binding = {p.variable: a for p, a in zip(op.params, t.action.args, strict=True)}
            for lit in extras.get(op.name, ()):
                assert lit.substitute(binding).holds(t.pre)


def test_a_skeleton_without_negative_preconditions_learns_none(run: Run) -> None:
    assert "negative-preconditions" not in run.skeleton.declared_requirements
    for op in run.learned.domain.operators:
        assert all(lit.positive for lit in op.preconditions), op.name


# --- (c) plans made with the learned domain are valid for the truth ----------------------------


def _validate_with_up(domain_file: Path, problem_file: Path, plan_text: str) -> None:
    from unified_planning.engines import ValidationResultStatus
    from unified_planning.io import PDDLReader
    from unified_planning.shortcuts import PlanValidator, get_environment

    get_environment().credits_stream = None
    reader = PDDLReader()
    problem = reader.parse_problem(str(domain_file), str(problem_file))
    up_plan = reader.parse_plan_string(problem, plan_text)
    with PlanValidator(name="sequential_plan_validator") as validator:
        result = validator.validate(problem, up_plan)
    assert result.status is ValidationResultStatus.VALID, result.log_messages


PLAN_SIZES: dict[str, dict[str, int]] = {
    "blocksworld": {"blocks": 5},
    "gripper": {"rooms": 3, "balls": 4},
    "hanoi": {"discs": 3},
    "logistics": {"cities": 2, "packages": 3},
    "cell": {"zones": 4, "blocks": 3},
}


def test_plans_with_the_learned_domain_are_valid_for_the_truth(
    run: Run, planner: Planner, tmp_path: Path
) -> None:
    """`planner` is the session's warm planner (conftest.py)."""
    from demoplan.pddl import problem_to_pddl

    rng = random.Random(f"plan-{run.name}")
    for i in range(3):
        problem = corpus.random_problem(run.name, rng, 100 + i, **PLAN_SIZES[run.name])
        result = plan(Task(run.learned.domain, problem), planner, timeout=20)
        assert result.solved, (problem.name, result.outcome, result.log[-500:])
        assert result.plan is not None
        states = simulate(Task(run.truth, problem), result.plan.steps)
        assert corpus.goal_reached(problem, states[-1])
        problem_file = tmp_path / f"{problem.name}.pddl"
        problem_file.write_text(problem_to_pddl(problem, run.truth))
        _validate_with_up(corpus.domain_path(run.name), problem_file, result.plan.ipc())


# --- (d) both formats say the same -------------------------------------------------------------


def _essence(demos: list[Demonstration]) -> list[tuple[object, ...]]:
    return [(d.action, d.roles, d.pre, d.post, d.succeeded) for d in demos]


def test_sam_and_amlgym_files_of_a_walk_give_the_same_demonstrations(run: Run) -> None:
    assert [p.name for p in run.amlgym] == [f"{i}_{run.name}_traj" for i in range(1, PROBLEMS + 1)]
    assert all(
        (p.parent / f"{p.name.removesuffix('_traj')}_prob.pddl").exists() for p in run.amlgym
    )
    assert all(p.suffix == ".trajectory" and p.with_suffix(".pddl").exists() for p in run.sam)
    assert _essence(run.sam_demos) == _essence(run.amlgym_demos)
    assert len(run.sam_demos) == sum(len(w.transitions) for w in run.walks)


def test_sam_and_amlgym_files_of_a_walk_give_the_same_learned_domain(run: Run) -> None:
    from_amlgym = learn_domain(run.skeleton, run.amlgym_demos)
    assert from_amlgym.domain == run.learned.domain
    assert from_amlgym.unlearned == run.learned.unlearned


def test_demonstrations_remember_file_and_line(run: Run) -> None:
    first = run.sam_demos[0]
    path, line = first.source.rsplit(":", 1)
    assert Path(path) == run.sam[0]
    text = Path(path).read_text().splitlines()[int(line) - 1]
    assert text.startswith("(operator: ")


# --- (e) failed transitions --------------------------------------------------------------------


@pytest.mark.parametrize("name", DOMAINS)
def test_failed_transitions_leave_a_conservative_model_unchanged(name: str, tmp_path: Path) -> None:
    walks = corpus.walks(name, random.Random(f"fail-{name}"), 2, 40, failures=0.3)
    skeleton = corpus.skeleton(name)
    paths = corpus.write_walks(tmp_path, walks, "sam")
    assert "(:transition_status failure)" in paths[0].read_text()
    demos = _read(paths, skeleton)

    failures = [d for d in demos if not d.succeeded]
    expected = [t for w in walks for t in w.failures]
    assert len(failures) == len(expected) > 0
    for demo, t in zip(failures, expected, strict=True):
        assert demo.action == t.action.name
        assert tuple(o for _, o in demo.roles) == t.action.args
        assert demo.pre == demo.post == t.pre

    with_failures = learn_domain(skeleton, demos)
    without = learn_domain(skeleton, [d for d in demos if d.succeeded])
    assert with_failures.domain == without.domain
    for demo in failures:  # the conservative model already refuses every failure
        op = with_failures.domain.operator(demo.action)
        assert not op.ground([o for _, o in demo.roles]).applicable(demo.pre)


def test_failed_transitions_are_skipped_in_amlgym_files(tmp_path: Path) -> None:
    walks = corpus.walks("cell", random.Random("amlgym-failures"), 1, 20, failures=0.5)
    assert walks[0].failures
    (path,) = corpus.write_walks(tmp_path, walks, "amlgym")
    demos = read_trajectory(path, corpus.skeleton("cell"))
    assert all(d.succeeded for d in demos)
    assert len(demos) == len(walks[0].successes)


def _manipulating(demos: list[Demonstration], role: str) -> list[Demonstration]:
    return [dataclasses.replace(d, manipulated=role) for d in demos]


def test_failures_add_a_precondition_to_the_changed_model_of_the_cell(tmp_path: Path) -> None:
    """The `changed` policy, focused on the moved block, misses that the target zone must be
    empty; seeing the move fail onto an occupied zone adds it."""
    walks = corpus.walks("cell", random.Random("changed-cell"), PROBLEMS, STEPS, failures=0.4)
    skeleton = corpus.skeleton("cell")
    demos = _manipulating(_read(corpus.write_walks(tmp_path, walks, "sam"), skeleton), "obj")
    failures = [d for d in demos if not d.succeeded]

    naive = learn_domain(skeleton, [d for d in demos if d.succeeded], Policy.CHANGED)
    naive_op = naive.domain.operator("moveObject")
    assert naive_op.preconditions == {pos("at", "?obj", "?from")}
    assert naive_op.add == {pos("at", "?obj", "?to").atom}
    assert naive_op.delete == {pos("at", "?obj", "?from").atom}
    allowed = [d for d in failures if naive_op.ground([o for _, o in d.roles]).applicable(d.pre)]
    assert allowed, "no failure the naive model allows: generate more near misses"

    taught = learn_domain(skeleton, demos, Policy.CHANGED)
    op = taught.domain.operator("moveObject")
    assert op.preconditions == {pos("at", "?obj", "?from"), pos("empty", "?to")}
    assert (op.add, op.delete) == (naive_op.add, naive_op.delete)
    for demo in failures:
        assert not op.ground([o for _, o in demo.roles]).applicable(demo.pre), demo.label()
    assert any("added precondition (empty ?to)" in note for note in taught.notes)


def test_failures_do_not_change_an_unfocused_changed_model_of_the_cell(tmp_path: Path) -> None:
    """Without a manipulated object, `changed` already keeps both used-up facts."""
    walks = corpus.walks("cell", random.Random("changed-cell"), PROBLEMS, STEPS, failures=0.4)
    skeleton = corpus.skeleton("cell")
    demos = _read(corpus.write_walks(tmp_path, walks, "sam"), skeleton)
    with_failures = learn_domain(skeleton, demos, Policy.CHANGED)
    without = learn_domain(skeleton, [d for d in demos if d.succeeded], Policy.CHANGED)
    assert with_failures.domain == without.domain
    assert with_failures.domain.operator("moveObject").preconditions == {
        pos("at", "?obj", "?from"),
        pos("empty", "?to"),
    }


# --- (f) requirements decide which preconditions can be learned --------------------------------


def _variant(name: str, tmp_path: Path, *requirements: str) -> Domain:
    path = tmp_path / f"{name}-skeleton.pddl"
    path.write_text(corpus.skeleton_text(name, *requirements))
    return read_domain(path)


def test_a_skeleton_with_negative_preconditions_learns_them(run: Run, tmp_path: Path) -> None:
    skeleton = _variant(run.name, tmp_path, ":negative-preconditions")
    assert "negative-preconditions" in skeleton.declared_requirements
    learned = learn_domain(skeleton, run.sam_demos).domain
    negatives = {
        op.name: {lit for lit in op.preconditions if not lit.positive} for op in learned.operators
    }
    assert any(negatives.values())
    assert not any(lit.is_equality for lits in negatives.values() for lit in lits)
    for op in learned.operators:
        truth = run.truth.operator(op.name)
        assert truth.preconditions <= op.preconditions
        assert {lit for lit in op.preconditions if lit.positive} == (
            run.learned.domain.operator(op.name).preconditions
        )
        assert (op.add, op.delete) == (truth.add, truth.delete)


@pytest.mark.parametrize("run", ["cell"], indirect=True)
def test_the_cell_learns_exactly_its_negative_preconditions_and_inequality(
    run: Run, tmp_path: Path
) -> None:
    positive = run.truth.operator("moveObject").preconditions
    negative = _variant("cell", tmp_path, ":negative-preconditions")
    op = learn_domain(negative, run.sam_demos).domain.operator("moveObject")
    assert op.preconditions == positive | CELL_NEGATIVE
    both = _variant("cell", tmp_path, ":negative-preconditions", ":equality")
    op = learn_domain(both, run.sam_demos).domain.operator("moveObject")
    assert op.preconditions == positive | CELL_NEGATIVE | {CELL_INEQUALITY}
    equality_only = _variant("cell", tmp_path, ":equality")
    op = learn_domain(equality_only, run.sam_demos).domain.operator("moveObject")
    assert op.preconditions == positive | {CELL_INEQUALITY}  # :equality alone allows it


# --- the naive invariant, property style -------------------------------------------------------


@settings(max_examples=30, deadline=None, database=None)
@given(
    name=st.sampled_from(DOMAINS),
    seed=st.integers(0, 2**32 - 1),
    steps=st.integers(1, 15),
    negative=st.booleans(),
)
def test_the_conservative_model_replays_every_demonstration(
    name: str, seed: int, steps: int, negative: bool
) -> None:
    rng = random.Random(seed)
    walks = corpus.walks(name, rng, 2, steps, failures=0.2)
    demos = [d for w in walks for d in corpus.demonstrations(w)]
    skeleton = (
        corpus.skeleton_variant(name, ":negative-preconditions")
        if negative
        else corpus.skeleton(name)
    )
    learned = learn_domain(skeleton, demos).domain
    learned_names = {o.name for o in learned.operators}
    for demo in demos:
        args = [o for _, o in demo.roles]
        if not demo.succeeded:
            # Truly inapplicable there; the learned model, when it has the action, agrees.
            if demo.action in learned_names:
                assert not learned.operator(demo.action).ground(args).applicable(demo.pre)
            continue
        ground = learned.operator(demo.action).ground(args)
        assert ground.applicable(demo.pre), demo.label()
        after = ground.apply(demo.pre)
        mine = set(args) | set(learned.constants)

        def over_params(s: State, mine: set[str] = mine) -> State:
            return frozenset(a for a in s if set(a.args) <= mine)

        assert over_params(after) == over_params(demo.post), demo.label()
        assert after == demo.post  # the corpus domains change nothing else


def test_problems_are_written_for_the_skeleton_too() -> None:
    """Trajectories are read against the skeleton: its problems must be the same text."""
    from demoplan.pddl import problem_to_pddl

    for name in DOMAINS:
        problem: Problem = corpus.random_problem(name, random.Random(name))
        assert problem_to_pddl(problem, corpus.true_domain(name)) == problem_to_pddl(
            problem, corpus.skeleton(name)
        )


# --- one object in two roles ------------------------------------------------------------------


def _shared_walks(name: str, seed: int, problems: int, steps: int) -> list[corpus.Walk]:
    return corpus.walks(name, random.Random(seed), problems, steps, distinct=False)


@pytest.mark.parametrize("name", corpus.SHARED_OBJECT_DOMAINS)
def test_one_object_in_two_roles_never_makes_the_model_believe_a_false_fact(name: str) -> None:
    """Steps that bind one object to two parameters (a floor that is also a count) change a
    fact that lifts onto both: the learned model may miss an effect it cannot tell apart, but
    wherever it applies it never predicts a fact the true domain does not make true."""
    skeleton = corpus.skeleton(name)
    held_out = [t for w in _shared_walks(name, 99, 3, 60) for t in w.transitions if t.succeeded]
    shared = 0
    for seed in range(6):
        walks = _shared_walks(name, seed, 1, 40)
        demos = [d for w in walks for d in corpus.demonstrations(w, skeleton)]
        shared += sum(len({o for _, o in d.roles}) < len(d.roles) for d in demos)
        learned = learn_domain(skeleton, demos, Policy.CONSERVATIVE).domain
        task = Task(learned, walks[0].task.problem)
        names = {op.name for op in learned.operators}
        for op in learned.operators:
            true = corpus.true_domain(name).operator(op.name)
            for extra in op.add - true.add:
                # Only a lifting the preconditions make ground like a true add effect.
                assert any(_equal_under(extra, a, op.preconditions) for a in true.add), extra
        for t in held_out:
            if t.action.name not in names:
                continue
            ground = learned.operator(t.action.name).ground(t.action.args)
            if ground.applicable(t.pre):
                assert ground.apply(t.pre) <= t.post, (seed, t.action, ground.apply(t.pre) - t.post)
        assert task.domain is learned
    assert shared > 20  # the walks do bind one object to two parameters


def _equal_under(a: object, b: object, pre: frozenset[Literal]) -> bool:
    from demoplan.world import Atom

    assert isinstance(a, Atom) and isinstance(b, Atom)
    if a.predicate != b.predicate:
        return False
    pairs = [(x, y) for x, y in zip(a.args, b.args, strict=True) if x != y]
    return all(pos("=", *sorted(pair)) in pre for pair in pairs)


@pytest.mark.parametrize("name", corpus.SHARED_OBJECT_DOMAINS)
def test_with_enough_steps_one_object_in_two_roles_learns_the_true_effects(name: str) -> None:
    skeleton, truth = corpus.skeleton(name), corpus.true_domain(name)
    demos = [d for w in _shared_walks(name, 0, 10, 60) for d in corpus.demonstrations(w, skeleton)]
    learned = learn_domain(skeleton, demos, Policy.CONSERVATIVE).domain
    assert sorted(op.name for op in learned.operators) == sorted(op.name for op in truth.operators)
    for op in learned.operators:
        true = truth.operator(op.name)
        assert (op.add, op.delete) == (true.add, true.delete), op.name
