"""PDDL text in and out: domains, problems, and learning trajectories."""

from demoplan.pddl.reader import (
    read_domain,
    read_domain_text,
    read_problem,
    read_problem_text,
    read_task,
)
from demoplan.pddl.writer import domain_to_pddl, operator_to_pddl, problem_to_pddl

__all__ = [
    "domain_to_pddl",
    "operator_to_pddl",
    "problem_to_pddl",
    "read_domain",
    "read_domain_text",
    "read_problem",
    "read_problem_text",
    "read_task",
]
