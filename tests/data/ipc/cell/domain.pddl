; The work cell: blocks on zones, one block per zone.
(define (domain cell)
  (:requirements :strips :typing)
  (:types block zone)
  (:predicates
    (at ?b - block ?z - zone)
    (empty ?z - zone))

  (:action moveObject
    :parameters (?obj - block ?from - zone ?to - zone)
    :precondition (and (at ?obj ?from) (empty ?to))
    :effect (and (at ?obj ?to)
                 (not (at ?obj ?from))
                 (empty ?from)
                 (not (empty ?to))))
)
