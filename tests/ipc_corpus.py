"""A corpus of standard planning domains for tests: random solvable problems, random walks, and
the two trajectory formats the action-model-learning community uses.

Everything here runs on demoplan's own core (`read_domain`, `Task.ground_actions`,
`GroundAction.applicable/apply`, `problem_to_pddl`), so the tests exercise the same semantics the
learner and the planner use. Randomness always comes from a `random.Random` the caller seeds.

* SAM: `X.trajectory` beside `X.pddl`:
  `( (:init ...) (operator: (a x y)) (:state ...) ... )`, optionally with failed transitions
  `(operator: (a x y)) (:transition_status failure) (:state <unchanged>)`.
* AMLGym: `N_<domain>_traj` beside `N_<domain>_prob.pddl`:
  `(:trajectory (:state ...) (:action (a x y)) (:state ...) ...)`; it has no failed transitions.
"""

from __future__ import annotations

import itertools
import random
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from functools import cache
from pathlib import Path

from demoplan.induction import Demonstration
from demoplan.pddl import problem_to_pddl, read_domain, read_domain_text
from demoplan.world import Atom, Domain, GroundAction, Literal, Problem, State, Task, pos

DATA = Path(__file__).parent / "data" / "ipc"
DOMAINS = ("blocksworld", "gripper", "hanoi", "logistics", "cell")
#: Domains whose steps may bind one object to two parameters of the same type.
SHARED_OBJECT_DOMAINS = ("elevators", "tpp", "childsnack")


def domain_path(name: str) -> Path:
    return DATA / name / "domain.pddl"


def skeleton_path(name: str) -> Path:
    return DATA / name / "skeleton.pddl"


@cache
def true_domain(name: str) -> Domain:
    return read_domain(domain_path(name))


@cache
def skeleton(name: str) -> Domain:
    return read_domain(skeleton_path(name))


def skeleton_text(name: str, *requirements: str) -> str:
    """The skeleton's text with extra requirements declared (e.g. ":negative-preconditions")."""
    text = skeleton_path(name).read_text()
    head = "(:requirements :strips"
    assert head in text, f"{skeleton_path(name)} does not declare {head}"
    return text.replace(head, " ".join([head, *requirements]), 1)


@cache
def skeleton_variant(name: str, *requirements: str) -> Domain:
    """The skeleton, declaring extra requirements."""
    return read_domain_text(skeleton_text(name, *requirements), f"{name}-skeleton")


# --- random solvable problems ----------------------------------------------------------------


def _atoms(*tuples: tuple[str, ...]) -> frozenset[Atom]:
    return frozenset(Atom(t[0], tuple(t[1:])) for t in tuples)


def _towers(items: Sequence[str], rng: random.Random, stacks: int | None = None) -> list[list[str]]:
    """Items shuffled into towers, bottom first; `stacks` fixes their number (some may be empty)."""
    order = list(items)
    rng.shuffle(order)
    if stacks is None:
        towers: list[list[str]] = []
        for item in order:
            if towers and rng.random() < 0.6:
                rng.choice(towers).append(item)
            else:
                towers.append([item])
        return towers
    fixed: list[list[str]] = [[] for _ in range(stacks)]
    for item in order:
        rng.choice(fixed).append(item)
    return fixed


def blocksworld_problem(rng: random.Random, index: int = 1, blocks: int = 4) -> Problem:
    names = [f"b{i}" for i in range(1, blocks + 1)]

    def facts(towers: list[list[str]]) -> set[tuple[str, ...]]:
        out: set[tuple[str, ...]] = set()
        for tower in towers:
            out.add(("ontable", tower[0]))
            out.add(("clear", tower[-1]))
            out.update(("on", upper, lower) for lower, upper in itertools.pairwise(tower))
        return out

    init = facts(_towers(names, rng)) | {("handempty",)}
    while True:
        target = facts(_towers(names, rng))
        goal = {f for f in target if f[0] == "on"} or {f for f in target if f[0] == "ontable"}
        if not goal <= init:
            break
    return Problem(
        f"blocksworld-{index}",
        "blocksworld",
        dict.fromkeys(names, "block"),
        _atoms(*init),
        tuple(pos(*f) for f in sorted(goal)),
    )


def gripper_problem(rng: random.Random, index: int = 1, rooms: int = 3, balls: int = 3) -> Problem:
    room_names = [f"room{i}" for i in range(1, rooms + 1)]
    ball_names = [f"ball{i}" for i in range(1, balls + 1)]
    grippers = ["left", "right"]
    init: set[tuple[str, ...]] = {("at-robby", rng.choice(room_names))}
    init |= {("room", r) for r in room_names} | {("gripper", g) for g in grippers}
    init |= {("free", g) for g in grippers} | {("ball", b) for b in ball_names}
    where = {b: rng.choice(room_names) for b in ball_names}
    init |= {("at", b, r) for b, r in where.items()}
    goal = {b: rng.choice([r for r in room_names if r != where[b]]) for b in ball_names}
    return Problem(
        f"gripper-{index}",
        "gripper",
        dict.fromkeys([*room_names, *ball_names, *grippers], "object"),
        _atoms(*init),
        tuple(pos("at", b, r) for b, r in sorted(goal.items())),
    )


def hanoi_problem(rng: random.Random, index: int = 1, discs: int = 3) -> Problem:
    """Discs d1 (smallest) ... dn on three pegs in any legal configuration."""
    pegs = ["peg1", "peg2", "peg3"]
    disc_names = [f"d{i}" for i in range(1, discs + 1)]

    def facts(stacks: list[list[str]]) -> set[tuple[str, ...]]:
        out: set[tuple[str, ...]] = set()
        for peg, stack in zip(pegs, stacks, strict=True):
            ordered = sorted(stack, key=lambda d: -int(d[1:]))  # largest at the bottom
            chain = [peg, *ordered]
            out.update(("on", upper, lower) for lower, upper in itertools.pairwise(chain))
            out.add(("clear", chain[-1]))
        return out

    static = {("smaller", p, d) for p in pegs for d in disc_names}
    static |= {
        ("smaller", disc_names[j], disc_names[i]) for i in range(discs) for j in range(i + 1, discs)
    }
    init = facts(_towers(disc_names, rng, stacks=3))
    while True:
        goal = {f for f in facts(_towers(disc_names, rng, stacks=3)) if f[0] == "on"}
        if not goal <= init:
            break
    return Problem(
        f"hanoi-{index}",
        "hanoi",
        dict.fromkeys([*pegs, *disc_names], "object"),
        _atoms(*(init | static)),
        tuple(pos(*f) for f in sorted(goal)),
    )


def logistics_problem(
    rng: random.Random, index: int = 1, cities: int = 2, packages: int = 3, airplanes: int = 1
) -> Problem:
    """Each city has an airport, one or two other locations and a truck; airplanes start at
    airports. Every place is reachable for a package, so every goal is."""
    objects: dict[str, str] = {}
    init: set[tuple[str, ...]] = set()
    places: list[str] = []
    airports: list[str] = []
    for c in range(1, cities + 1):
        city = f"city{c}"
        objects[city] = "city"
        airport = f"apt{c}"
        objects[airport] = "airport"
        airports.append(airport)
        here = [airport]
        for k in range(1, rng.randint(1, 2) + 1):
            loc = f"loc{c}-{k}"
            objects[loc] = "location"
            here.append(loc)
        init |= {("in-city", p, city) for p in here}
        truck = f"truck{c}"
        objects[truck] = "truck"
        init.add(("at", truck, rng.choice(here)))
        places += here
    for a in range(1, airplanes + 1):
        plane = f"plane{a}"
        objects[plane] = "airplane"
        init.add(("at", plane, rng.choice(airports)))
    goal = []
    for p in range(1, packages + 1):
        pkg = f"pkg{p}"
        objects[pkg] = "package"
        start = rng.choice(places)
        init.add(("at", pkg, start))
        goal.append(pos("at", pkg, rng.choice([x for x in places if x != start])))
    return Problem(f"logistics-{index}", "logistics", objects, _atoms(*init), tuple(goal))


def cell_problem(rng: random.Random, index: int = 1, zones: int = 4, blocks: int = 2) -> Problem:
    """Blocks on distinct zones, at least one zone empty; the goal puts them elsewhere."""
    assert blocks < zones
    zone_names = [f"z{i}" for i in range(1, zones + 1)]
    block_names = [f"b{i}" for i in range(1, blocks + 1)]
    start = dict(zip(block_names, rng.sample(zone_names, blocks), strict=True))
    while True:
        target = dict(zip(block_names, rng.sample(zone_names, blocks), strict=True))
        if target != start:
            break
    init = {("at", b, z) for b, z in start.items()}
    init |= {("empty", z) for z in zone_names if z not in start.values()}
    return Problem(
        f"cell-{index}",
        "cell",
        {**dict.fromkeys(block_names, "block"), **dict.fromkeys(zone_names, "zone")},
        _atoms(*init),
        tuple(pos("at", b, z) for b, z in sorted(target.items())),
    )


def elevators_problem(
    rng: random.Random, index: int = 1, floors: int = 4, passengers: int = 3
) -> Problem:
    """Floors n0..n(k) double as passenger counts, as in the IPC's elevators domain."""
    counts = [f"n{i}" for i in range(floors)]
    people = [f"p{i}" for i in range(passengers)]
    init: set[tuple[str, ...]] = {("lift-at", "e0", rng.choice(counts)), ("passengers", "e0", "n0")}
    init |= {("next", a, b) for a, b in itertools.pairwise(counts)}
    init |= {("above", a, b) for i, a in enumerate(counts) for b in counts[i + 1 :]}
    init |= {("can-hold", "e0", n) for n in counts[1:3]}
    start = {p: rng.choice(counts) for p in people}
    init |= {("passenger-at", p, f) for p, f in start.items()}
    goal = {p: rng.choice([f for f in counts if f != start[p]]) for p in people}
    return Problem(
        f"elevators-{index}",
        "elevators",
        {"e0": "elevator", **dict.fromkeys(people, "passenger"), **dict.fromkeys(counts, "count")},
        _atoms(*init),
        tuple(pos("passenger-at", p, f) for p, f in sorted(goal.items())),
    )


def tpp_problem(rng: random.Random, index: int = 1, goods: int = 2, levels: int = 3) -> Problem:
    """Stock levels l0..l(k): one level often fills two parameters of a step."""
    names = [f"l{i}" for i in range(levels)]
    items = [f"g{i}" for i in range(goods)]
    init: set[tuple[str, ...]] = {("at", "truck0", "depot0")}
    init |= {("next", b, a) for a, b in itertools.pairwise(names)}
    init |= {("connected", "depot0", "market0"), ("connected", "market0", "depot0")}
    for g in items:
        init |= {
            ("on-sale", g, "market0", rng.choice(names[1:])),
            ("ready-to-load", g, "market0", "l0"),
        }
        init |= {("loaded", g, "truck0", "l0"), ("stored", g, "l0")}
    return Problem(
        f"tpp-{index}",
        "tpp",
        {"truck0": "truck", "depot0": "depot", "market0": "market",
         **dict.fromkeys(items, "goods"), **dict.fromkeys(names, "level")},
        _atoms(*init),
        tuple(pos("stored", g, "l1") for g in items),
    )  # fmt: skip


def childsnack_problem(rng: random.Random, index: int = 1, children: int = 2) -> Problem:
    kids = [f"child{i}" for i in range(children)]
    places = ["kitchen", "table1", "table2"]
    init: set[tuple[str, ...]] = {("kitchen", "kitchen"), ("at", "tray0", "kitchen")}
    for i, kid in enumerate(kids):
        init |= {("at-kitchen-bread", f"bread{i}"), ("at-kitchen-content", f"content{i}")}
        init |= {("no-sandwich", f"sandw{i}"), ("waiting", kid, rng.choice(places[1:]))}
    objects = {"tray0": "tray", **dict.fromkeys(places, "place"), **dict.fromkeys(kids, "child")}
    for i in range(children):
        objects |= {f"bread{i}": "bread", f"content{i}": "content", f"sandw{i}": "sandwich"}
    return Problem(
        f"childsnack-{index}",
        "childsnack",
        objects,
        _atoms(*init),
        tuple(pos("served", kid) for kid in kids),
    )


GENERATORS: dict[str, Callable[..., Problem]] = {
    "blocksworld": blocksworld_problem,
    "gripper": gripper_problem,
    "hanoi": hanoi_problem,
    "logistics": logistics_problem,
    "cell": cell_problem,
    "elevators": elevators_problem,
    "tpp": tpp_problem,
    "childsnack": childsnack_problem,
}


def random_problem(name: str, rng: random.Random, index: int = 1, **size: int) -> Problem:
    return GENERATORS[name](rng, index, **size)


# --- random walks ------------------------------------------------------------------------------


@dataclass(frozen=True)
class Transition:
    action: GroundAction
    pre: State
    post: State
    succeeded: bool = True


@dataclass(frozen=True)
class Walk:
    task: Task
    transitions: tuple[Transition, ...]

    @property
    def init(self) -> State:
        return self.task.problem.init

    @property
    def successes(self) -> tuple[Transition, ...]:
        return tuple(t for t in self.transitions if t.succeeded)

    @property
    def failures(self) -> tuple[Transition, ...]:
        return tuple(t for t in self.transitions if not t.succeeded)


def ground_actions(task: Task, distinct: bool = True) -> list[GroundAction]:
    """Every grounding of the task's actions; with `distinct`, only those binding different
    objects to different parameters (what SAM-style learners assume of their input)."""
    return [ga for ga in task.ground_actions() if not distinct or len(set(ga.args)) == len(ga.args)]


def random_walk(
    task: Task,
    rng: random.Random,
    steps: int,
    *,
    failures: float = 0.0,
    near_miss: bool = True,
    distinct: bool = True,
) -> Walk:
    """`steps` applicable actions from the initial state, each chosen uniformly (stops early at a
    dead end). With probability `failures` a step is preceded by an attempt of an action that
    is not applicable: with `near_miss`, one whose preconditions all hold but one, when any is."""
    actions = ground_actions(task, distinct)
    current = task.problem.init
    transitions: list[Transition] = []
    for _ in range(steps):
        applicable = [ga for ga in actions if ga.applicable(current)]
        if failures and rng.random() < failures:
            blocked = [ga for ga in actions if not ga.applicable(current)]
            if near_miss:
                close = [ga for ga in blocked if len(ga.failed_preconditions(current)) == 1]
                blocked = close or blocked
            if blocked:
                transitions.append(Transition(rng.choice(blocked), current, current, False))
        if not applicable:
            break
        ga = rng.choice(applicable)
        after = ga.apply(current)
        transitions.append(Transition(ga, current, after))
        current = after
    return Walk(task, tuple(transitions))


def walks(
    name: str,
    rng: random.Random,
    problems: int,
    steps: int,
    *,
    failures: float = 0.0,
    first_index: int = 1,
    distinct: bool = True,
    **size: int,
) -> list[Walk]:
    """Random walks on fresh random problems of a corpus domain, under the true domain; with
    `distinct` false, steps may bind one object to several parameters."""
    domain = true_domain(name)
    out = []
    for i in range(first_index, first_index + problems):
        task = Task(domain, random_problem(name, rng, i, **size))
        out.append(random_walk(task, rng, steps, failures=failures, distinct=distinct))
    return out


def demonstrations(walk: Walk, domain: Domain | None = None) -> list[Demonstration]:
    """The walk's transitions as demonstrations, without going through files."""
    domain = domain or walk.task.domain
    out = []
    for i, t in enumerate(walk.transitions, 1):
        op = domain.operator(t.action.name)
        out.append(
            Demonstration(
                action=op.name,
                roles=tuple((p.name, a) for p, a in zip(op.params, t.action.args, strict=True)),
                objects=walk.task.objects,
                pre=t.pre,
                post=t.post,
                succeeded=t.succeeded,
                source=f"{walk.task.problem.name}:{i}",
            )
        )
    return out


# --- the two trajectory formats ----------------------------------------------------------------


def _state_text(head: str, s: State) -> str:
    return f"({head} {' '.join(str(a) for a in sorted(s))})"


def sam_text(walk: Walk) -> str:
    lines = ["(", _state_text(":init", walk.init)]
    for t in walk.transitions:
        lines.append(f"(operator: {t.action})")
        if not t.succeeded:
            lines.append("(:transition_status failure)")
        lines.append(_state_text(":state", t.post))
    lines.append(")")
    return "\n".join(lines) + "\n"


def amlgym_text(walk: Walk) -> str:
    """AMLGym has no failed transitions: they are left out."""
    lines = ["(:trajectory", _state_text(":state", walk.init)]
    for t in walk.successes:
        lines.append(f"(:action {t.action})")
        lines.append(_state_text(":state", t.post))
    lines.append(")")
    return "\n".join(lines) + "\n"


def write_sam(directory: Path, stem: str, walk: Walk) -> Path:
    """`stem.pddl` (the problem) and `stem.trajectory`; returns the trajectory's path."""
    directory.mkdir(parents=True, exist_ok=True)
    (directory / f"{stem}.pddl").write_text(problem_to_pddl(walk.task.problem, walk.task.domain))
    path = directory / f"{stem}.trajectory"
    path.write_text(sam_text(walk))
    return path


def write_amlgym(directory: Path, index: int, walk: Walk) -> Path:
    """`N_<domain>_prob.pddl` and `N_<domain>_traj`; returns the trajectory's path."""
    directory.mkdir(parents=True, exist_ok=True)
    name = walk.task.domain.name
    problem = problem_to_pddl(walk.task.problem, walk.task.domain)
    (directory / f"{index}_{name}_prob.pddl").write_text(problem)
    path = directory / f"{index}_{name}_traj"
    path.write_text(amlgym_text(walk))
    return path


def write_walks(directory: Path, walk_list: Sequence[Walk], fmt: str = "sam") -> list[Path]:
    if fmt == "sam":
        return [write_sam(directory, f"p{i}", w) for i, w in enumerate(walk_list, 1)]
    if fmt == "amlgym":
        return [write_amlgym(directory, i, w) for i, w in enumerate(walk_list, 1)]
    raise ValueError(f"unknown trajectory format {fmt!r}; known: sam, amlgym")


# --- comparing models --------------------------------------------------------------------------


def preconditions(domain: Domain) -> dict[str, frozenset[Literal]]:
    return {op.name: op.preconditions for op in domain.operators}


def goal_reached(problem: Problem, s: State) -> bool:
    return all(lit.holds(s) for lit in problem.goal)
