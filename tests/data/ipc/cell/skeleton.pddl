; Work cell skeleton: the vocabulary and the action's parameters, nothing else.
(define (domain cell)
  (:requirements :strips :typing)
  (:types block zone)
  (:predicates
    (at ?b - block ?z - zone)
    (empty ?z - zone))
  (:action moveObject
    :parameters (?obj - block ?from - zone ?to - zone))
)
