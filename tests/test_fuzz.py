"""Fuzzing the command line with mutated input files (see fuzz_corpus.py): every input ends in
exit 0, 1 or 2 (130 when interrupted), never a traceback or a hang, and bad input is one line
on stderr. `benchmarks/fuzz.py` runs the same cases by the ten thousand."""

from __future__ import annotations

from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from demoplan.pddl import read_domain
from demoplan.planning import Planner
from fuzz_corpus import FORMATS, MUTATORS, Case, outcome_ok, run_case

EXAMPLES = 150

mutations = st.lists(
    st.tuples(st.sampled_from(sorted(MUTATORS)), st.integers(0, 2**32 - 1)), min_size=1, max_size=4
).map(tuple)


@pytest.mark.slow
@pytest.mark.parametrize("kind", FORMATS)
def test_mutated_inputs_end_in_a_known_exit(
    kind: str, planner: Planner, tmp_path_factory: pytest.TempPathFactory
) -> None:
    directory = tmp_path_factory.mktemp(f"fuzz-{kind}")

    @settings(
        max_examples=EXAMPLES,
        deadline=None,
        database=None,
        derandomize=True,
        suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
    )
    @given(st.builds(Case, st.just(kind), st.integers(0, 7), mutations))
    def check(case: Case) -> None:
        outcome, args = run_case(case, directory / "case", planner)
        assert outcome_ok(outcome) == "", (case, args, outcome)
        if kind == "trajectory":  # `learn -o` never damages what was there
            out = Path(args[-1])
            if out.read_text() != "previous result\n":
                assert outcome.code == 0
                read_domain(out)

    check()
