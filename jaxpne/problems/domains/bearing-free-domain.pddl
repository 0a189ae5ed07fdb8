;; Reading "free" of the bearing task (jaxpne/domains/readings.py, docs/bearing-domain.md): free
;; placement. Every place a bearing can lie on is an object of type place: the b spots of each table,
;; the handover stand and the human-inspection place. Places are not bound to bearings: a robot puts
;; the bearing it holds on ANY clear place it reaches, so the branching grows with b x places, as in a
;; real cell. Every place holds one bearing at a time (clear), the handover stand and the inspection
;; place included. Reachability is written as static facts (Sec. IV: each table and each camera is
;; reached by one robot; both reach the handover stand), so the reading is planned without action
;; reduction. The handover is the stand: the giver puts the bearing down there and the receiver picks
;; it up with either of its grasps.
;;
;; Grasps as in bearing-domain.pddl: a TOP grasp hides the top face; a SIDE grasp (big gripper only)
;; hides both side faces. A face can be presented to a camera only with a grasp that leaves it visible.
(define (domain bearing-inspection-free)
  (:requirements :strips :typing)
  (:types robot bearing place camera face)
  (:constants top bottom side1 side2 - face)
  (:predicates
    (grasps-top ?r - robot)                 ; static: gripper can grasp from the top
    (grasps-side ?r - robot)                ; static: gripper can grasp from the side
    (reaches-place ?r - robot ?p - place)   ; static: the robot reaches this place
    (reaches-camera ?r - robot ?c - camera) ; static: the robot reaches this camera
    (reaches-conveyor ?r - robot)           ; static: the robot reaches the conveyor
    (storage ?p - place)                    ; static: a table spot or the handover stand
    (inspection-place ?p - place)           ; static: the human-inspection place
    (free ?r - robot)                       ; gripper empty
    (holding-top ?r - robot ?b - bearing)   ; held with a top grasp
    (holding-side ?r - robot ?b - bearing)  ; held with a side grasp
    (on ?b - bearing ?p - place)            ; bearing lies on a place
    (clear ?p - place)                      ; place holds no bearing
    (presented ?b - bearing ?f - face)      ; sub-goal: face shown to an inspection camera
    (placed-hi ?b - bearing)                ; sub-goal: bearing was placed for human inspection
    (discarded ?b - bearing))               ; sub-goal: bearing discarded on the conveyor

  ;; --- any place: pick up (from a table spot, the handover stand or the inspection place) --------
  (:action pick-top
    :parameters (?r - robot ?b - bearing ?p - place)
    :precondition (and (reaches-place ?r ?p) (grasps-top ?r) (free ?r) (on ?b ?p))
    :effect (and (holding-top ?r ?b) (clear ?p) (not (free ?r)) (not (on ?b ?p))))
  (:action pick-side
    :parameters (?r - robot ?b - bearing ?p - place)
    :precondition (and (reaches-place ?r ?p) (grasps-side ?r) (free ?r) (on ?b ?p))
    :effect (and (holding-side ?r ?b) (clear ?p) (not (free ?r)) (not (on ?b ?p))))

  ;; --- put down on any clear table spot or on the handover stand ---------------------------------
  (:action place-top
    :parameters (?r - robot ?b - bearing ?p - place)
    :precondition (and (storage ?p) (reaches-place ?r ?p) (holding-top ?r ?b) (clear ?p))
    :effect (and (on ?b ?p) (free ?r) (not (clear ?p)) (not (holding-top ?r ?b))))
  (:action place-side
    :parameters (?r - robot ?b - bearing ?p - place)
    :precondition (and (storage ?p) (reaches-place ?r ?p) (holding-side ?r ?b) (clear ?p))
    :effect (and (on ?b ?p) (free ?r) (not (clear ?p)) (not (holding-side ?r ?b))))

  ;; --- presenting a face to a camera: only with a grasp that leaves the face visible --------------
  (:action present-top                      ; top face: visible only in a side grasp
    :parameters (?r - robot ?b - bearing ?c - camera)
    :precondition (and (reaches-camera ?r ?c) (holding-side ?r ?b))
    :effect (presented ?b top))
  (:action present-bottom-top               ; bottom face: visible in a top grasp ...
    :parameters (?r - robot ?b - bearing ?c - camera)
    :precondition (and (reaches-camera ?r ?c) (holding-top ?r ?b))
    :effect (presented ?b bottom))
  (:action present-bottom-side              ; ... and in a side grasp
    :parameters (?r - robot ?b - bearing ?c - camera)
    :precondition (and (reaches-camera ?r ?c) (holding-side ?r ?b))
    :effect (presented ?b bottom))
  (:action present-side1                    ; side faces: visible only in a top grasp
    :parameters (?r - robot ?b - bearing ?c - camera)
    :precondition (and (reaches-camera ?r ?c) (holding-top ?r ?b))
    :effect (presented ?b side1))
  (:action present-side2
    :parameters (?r - robot ?b - bearing ?c - camera)
    :precondition (and (reaches-camera ?r ?c) (holding-top ?r ?b))
    :effect (presented ?b side2))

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
