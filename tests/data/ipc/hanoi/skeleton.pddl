; Towers of Hanoi skeleton: the vocabulary and the action's parameters, nothing else.
(define (domain hanoi)
  (:requirements :strips)
  (:predicates
    (clear ?x)
    (on ?x ?y)
    (smaller ?x ?y))
  (:action move :parameters (?disc ?from ?to))
)
