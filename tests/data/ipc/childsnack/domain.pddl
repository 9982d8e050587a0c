; A childsnack-like domain: trays move between places with no rule against staying put, so a
; step may bind one place to both its source and its destination.
(define (domain childsnack)
  (:requirements :strips :typing)
  (:types child bread content sandwich tray place - object)
  (:predicates
    (at-kitchen-bread ?b - bread)
    (at-kitchen-content ?c - content)
    (at-kitchen-sandwich ?s - sandwich)
    (no-sandwich ?s - sandwich)
    (ontray ?s - sandwich ?t - tray)
    (at ?t - tray ?p - place)
    (waiting ?c - child ?p - place)
    (served ?c - child)
    (kitchen ?p - place))
  (:action make-sandwich
    :parameters (?s - sandwich ?b - bread ?c - content)
    :precondition (and (at-kitchen-bread ?b) (at-kitchen-content ?c) (no-sandwich ?s))
    :effect (and (not (at-kitchen-bread ?b)) (not (at-kitchen-content ?c))
                 (at-kitchen-sandwich ?s) (not (no-sandwich ?s))))
  (:action put-on-tray
    :parameters (?s - sandwich ?t - tray ?p - place)
    :precondition (and (at-kitchen-sandwich ?s) (at ?t ?p) (kitchen ?p))
    :effect (and (not (at-kitchen-sandwich ?s)) (ontray ?s ?t)))
  (:action serve
    :parameters (?s - sandwich ?c - child ?t - tray ?p - place)
    :precondition (and (ontray ?s ?t) (waiting ?c ?p) (at ?t ?p))
    :effect (and (not (ontray ?s ?t)) (served ?c)))
  (:action move-tray
    :parameters (?t - tray ?p1 - place ?p2 - place)
    :precondition (at ?t ?p1)
    :effect (and (not (at ?t ?p1)) (at ?t ?p2)))
)
