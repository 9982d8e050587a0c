; An elevators-like domain: floors and passenger counts are both `count` objects, so a step can
; bind one object to a floor and a count parameter at once (boarding on floor n1 with n1 aboard).
(define (domain elevators)
  (:requirements :strips :typing)
  (:types elevator passenger count - object)
  (:predicates
    (above ?f1 - count ?f2 - count)
    (lift-at ?l - elevator ?f - count)
    (passenger-at ?p - passenger ?f - count)
    (boarded ?p - passenger ?l - elevator)
    (passengers ?l - elevator ?n - count)
    (next ?n1 - count ?n2 - count)
    (can-hold ?l - elevator ?n - count))
  (:action move-up
    :parameters (?l - elevator ?f1 - count ?f2 - count)
    :precondition (and (lift-at ?l ?f1) (above ?f1 ?f2))
    :effect (and (lift-at ?l ?f2) (not (lift-at ?l ?f1))))
  (:action move-down
    :parameters (?l - elevator ?f1 - count ?f2 - count)
    :precondition (and (lift-at ?l ?f1) (above ?f2 ?f1))
    :effect (and (lift-at ?l ?f2) (not (lift-at ?l ?f1))))
  (:action board
    :parameters (?p - passenger ?l - elevator ?f - count ?n1 - count ?n2 - count)
    :precondition (and (lift-at ?l ?f) (passenger-at ?p ?f) (passengers ?l ?n1) (next ?n1 ?n2)
                       (can-hold ?l ?n2))
    :effect (and (not (passenger-at ?p ?f)) (boarded ?p ?l) (not (passengers ?l ?n1))
                 (passengers ?l ?n2)))
  (:action leave
    :parameters (?p - passenger ?l - elevator ?f - count ?n1 - count ?n2 - count)
    :precondition (and (lift-at ?l ?f) (boarded ?p ?l) (passengers ?l ?n1) (next ?n2 ?n1))
    :effect (and (passenger-at ?p ?f) (not (boarded ?p ?l)) (not (passengers ?l ?n1))
                 (passengers ?l ?n2)))
)
