"""Explanations of missing plans and diagnoses of failed steps, with suggested edits."""

from demoplan.diagnosis.diagnose import Diagnosis, Suggestion, SuggestionKind, diagnose
from demoplan.diagnosis.explain import Explanation, explain, relaxed_reachability

__all__ = [
    "Diagnosis",
    "Explanation",
    "Suggestion",
    "SuggestionKind",
    "diagnose",
    "explain",
    "relaxed_reachability",
]
