; Logistics skeleton: the vocabulary and each action's parameters, nothing else.
(define (domain logistics)
  (:requirements :strips :typing)
  (:types truck airplane - vehicle
          package vehicle - physobj
          airport location - place
          city place physobj - object)
  (:predicates
    (in-city ?loc - place ?city - city)
    (at ?obj - physobj ?loc - place)
    (in ?pkg - package ?veh - vehicle))
  (:action load-truck
    :parameters (?pkg - package ?truck - truck ?loc - place))
  (:action load-airplane
    :parameters (?pkg - package ?airplane - airplane ?loc - place))
  (:action unload-truck
    :parameters (?pkg - package ?truck - truck ?loc - place))
  (:action unload-airplane
    :parameters (?pkg - package ?airplane - airplane ?loc - place))
  (:action drive-truck
    :parameters (?truck - truck ?loc-from - place ?loc-to - place ?city - city))
  (:action fly-airplane
    :parameters (?airplane - airplane ?loc-from - airport ?loc-to - airport))
)
