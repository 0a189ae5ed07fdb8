;; Reading "turn" of the bearing task (jaxpne/domains/readings.py, docs/bearing-domain.md): the free
;; placement of bearing-free-domain.pddl (any bearing on any clear place it is carried to; every place,
;; the handover stand and the inspection place included, holds one bearing), plus a turning station
;; and cameras that look from below. A camera sees the face of the held bearing that points down, and
;; in a top grasp also the two side faces (a side grasp covers them). A bearing lies top face up, so
;; its top face can be presented only after it was turned over at the turning station: put it on the
;; station, clamp, turn, unclamp, pick it up again -- five steps that reach no sub-goal (a long
;; bridge). The station holds one bearing and is reached by both robots. Reachability is written as
;; static facts (Sec. IV), so the reading is planned without action reduction.
(define (domain bearing-inspection-turn)
  (:requirements :strips :typing)
  (:types robot bearing place camera face)
  (:constants top bottom side1 side2 - face)
  (:predicates
    (grasps-top ?r - robot)                 ; static: gripper can grasp from the top
    (grasps-side ?r - robot)                ; static: gripper can grasp from the side
    (reaches-place ?r - robot ?p - place)   ; static: the robot reaches this place
    (reaches-camera ?r - robot ?c - camera) ; static: the robot reaches this camera
    (reaches-conveyor ?r - robot)           ; static: the robot reaches the conveyor
    (storage ?p - place)                    ; static: a table spot, the handover stand or the turning station
    (turner ?p - place)                     ; static: the turning station
    (inspection-place ?p - place)           ; static: the human-inspection place
    (free ?r - robot)                       ; gripper empty
    (holding-top ?r - robot ?b - bearing)   ; held with a top grasp
    (holding-side ?r - robot ?b - bearing)  ; held with a side grasp
    (on ?b - bearing ?p - place)            ; bearing lies on a place
    (clear ?p - place)                      ; place holds no bearing
    (upright ?b - bearing)                  ; top face up (as the bearings arrive)
    (upside-down ?b - bearing)              ; top face down (turned over at the station)
    (unclamped ?b - bearing)                ; not clamped in the turning station (can be picked)
    (clamped ?b - bearing)                  ; clamped in the turning station
    (presented ?b - bearing ?f - face)      ; sub-goal: face shown to an inspection camera
    (placed-hi ?b - bearing)                ; sub-goal: bearing was placed for human inspection
    (discarded ?b - bearing))               ; sub-goal: bearing discarded on the conveyor

  ;; --- any place: pick up (from a table spot, the handover stand or the inspection place) --------
  (:action pick-top
    :parameters (?r - robot ?b - bearing ?p - place)
    :precondition (and (reaches-place ?r ?p) (grasps-top ?r) (free ?r) (on ?b ?p) (unclamped ?b))
    :effect (and (holding-top ?r ?b) (clear ?p) (not (free ?r)) (not (on ?b ?p))))
  (:action pick-side
    :parameters (?r - robot ?b - bearing ?p - place)
    :precondition (and (reaches-place ?r ?p) (grasps-side ?r) (free ?r) (on ?b ?p) (unclamped ?b))
    :effect (and (holding-side ?r ?b) (clear ?p) (not (free ?r)) (not (on ?b ?p))))

  ;; --- put down on any clear table spot, the handover stand or the turning station ---------------------------------
  (:action place-top
    :parameters (?r - robot ?b - bearing ?p - place)
    :precondition (and (storage ?p) (reaches-place ?r ?p) (holding-top ?r ?b) (clear ?p))
    :effect (and (on ?b ?p) (free ?r) (not (clear ?p)) (not (holding-top ?r ?b))))
  (:action place-side
    :parameters (?r - robot ?b - bearing ?p - place)
    :precondition (and (storage ?p) (reaches-place ?r ?p) (holding-side ?r ?b) (clear ?p))
    :effect (and (on ?b ?p) (free ?r) (not (clear ?p)) (not (holding-side ?r ?b))))

  ;; --- presenting to a camera from below: the face pointing down, and the sides in a top grasp --
  (:action present-bottom-top               ; bottom face: points down while the bearing is upright
    :parameters (?r - robot ?b - bearing ?c - camera)
    :precondition (and (reaches-camera ?r ?c) (holding-top ?r ?b) (upright ?b))
    :effect (presented ?b bottom))
  (:action present-bottom-side
    :parameters (?r - robot ?b - bearing ?c - camera)
    :precondition (and (reaches-camera ?r ?c) (holding-side ?r ?b) (upright ?b))
    :effect (presented ?b bottom))
  (:action present-top-top                  ; top face: points down only once turned over
    :parameters (?r - robot ?b - bearing ?c - camera)
    :precondition (and (reaches-camera ?r ?c) (holding-top ?r ?b) (upside-down ?b))
    :effect (presented ?b top))
  (:action present-top-side
    :parameters (?r - robot ?b - bearing ?c - camera)
    :precondition (and (reaches-camera ?r ?c) (holding-side ?r ?b) (upside-down ?b))
    :effect (presented ?b top))
  (:action present-side1                    ; side faces: visible only in a top grasp
    :parameters (?r - robot ?b - bearing ?c - camera)
    :precondition (and (reaches-camera ?r ?c) (holding-top ?r ?b))
    :effect (presented ?b side1))
  (:action present-side2
    :parameters (?r - robot ?b - bearing ?c - camera)
    :precondition (and (reaches-camera ?r ?c) (holding-top ?r ?b))
    :effect (presented ?b side2))

  ;; --- the turning station: clamp the bearing lying on it, turn it over, release it ----------------
  (:action clamp
    :parameters (?b - bearing ?p - place)
    :precondition (and (turner ?p) (on ?b ?p) (unclamped ?b))
    :effect (and (clamped ?b) (not (unclamped ?b))))
  (:action turn-over
    :parameters (?b - bearing ?p - place)
    :precondition (and (turner ?p) (on ?b ?p) (clamped ?b) (upright ?b))
    :effect (and (upside-down ?b) (not (upright ?b))))
  (:action turn-back
    :parameters (?b - bearing ?p - place)
    :precondition (and (turner ?p) (on ?b ?p) (clamped ?b) (upside-down ?b))
    :effect (and (upright ?b) (not (upside-down ?b))))
  (:action unclamp
    :parameters (?b - bearing ?p - place)
    :precondition (and (turner ?p) (on ?b ?p) (clamped ?b))
    :effect (and (unclamped ?b) (not (clamped ?b))))

  ;; --- human inspection: the inspection place, once all four faces were presented -----------------
  (:action place-hi-top
    :parameters (?r - robot ?b - bearing ?p - place)
    :precondition (and (inspection-place ?p) (reaches-place ?r ?p) (holding-top ?r ?b) (clear ?p)
                       (presented ?b top) (presented ?b bottom) (presented ?b side1) (presented ?b side2))
    :effect (and (on ?b ?p) (placed-hi ?b) (free ?r) (not (clear ?p)) (not (holding-top ?r ?b))))
  (:action place-hi-side
    :parameters (?r - robot ?b - bearing ?p - place)
    :precondition (and (inspection-place ?p) (reaches-place ?r ?p) (holding-side ?r ?b) (clear ?p)
                       (presented ?b top) (presented ?b bottom) (presented ?b side1) (presented ?b side2))
    :effect (and (on ?b ?p) (placed-hi ?b) (free ?r) (not (clear ?p)) (not (holding-side ?r ?b))))

  ;; --- discarding on the conveyor, after human inspection ----------------------------------------
  (:action discard-top
    :parameters (?r - robot ?b - bearing)
    :precondition (and (reaches-conveyor ?r) (holding-top ?r ?b) (placed-hi ?b))
    :effect (and (discarded ?b) (free ?r) (not (holding-top ?r ?b))))
  (:action discard-side
    :parameters (?r - robot ?b - bearing)
    :precondition (and (reaches-conveyor ?r) (holding-side ?r ?b) (placed-hi ?b))
    :effect (and (discarded ?b) (free ?r) (not (holding-side ?r ?b))))
)
