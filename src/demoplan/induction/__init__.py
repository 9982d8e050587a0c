"""From demonstrations to lifted operators: learning policies, proposals and user edits."""

from demoplan.induction.demonstration import Demonstration
from demoplan.induction.edits import (
    AddEffect,
    AddPrecondition,
    Edit,
    EditHistory,
    Lift,
    RemoveEffect,
    RemovePrecondition,
    Rename,
    Unlift,
)
from demoplan.induction.learn import (
    POLICIES,
    Learned,
    LearnedDomain,
    Policy,
    learn_domain,
    learn_operator,
)
from demoplan.induction.proposals import Proposal, proposals

__all__ = [
    "POLICIES",
    "AddEffect",
    "AddPrecondition",
    "Demonstration",
    "Edit",
    "EditHistory",
    "Learned",
    "LearnedDomain",
    "Lift",
    "Policy",
    "Proposal",
    "RemoveEffect",
    "RemovePrecondition",
    "Rename",
    "Unlift",
    "learn_domain",
    "learn_operator",
    "proposals",
]
