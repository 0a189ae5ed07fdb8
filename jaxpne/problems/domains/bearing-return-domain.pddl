;; Reading "return" of the bearing task (jaxpne/domains/readings.py, docs/bearing-domain.md):
;; after human inspection a bearing goes back to its own slot (the spot it started on, static fact
;; home) before it may be discarded, as when bearings are kept in a tray until the conveyor takes them.
;; return-top / return-side put it there and mark it (returned); discarding needs (returned).
;; Everything else is the default domain.
;; Bearing inspection with two stationary robot arms (Pfeiffer, Edgar, Pham, Sec. II and IV).
;; Written for jaxpne; see docs/bearing-domain.md for the reading of the paper behind every choice.
;;
;; Two grasps: a TOP grasp (through the shaft or over the top ring) hides the top face; a SIDE grasp
;; (jaws on the outer ring) hides both side faces. The small gripper can only grasp from the top, the
;; big gripper from the top and from the side (static predicates grasps-top / grasps-side).
;; A face can be presented to a camera only with a grasp that leaves it visible.
;; Kinematic reachability (which robot reaches which spot, camera, the conveyor, ...) is NOT encoded
;; here: action reduction removes unreachable ground actions from inverse kinematics.
(define (domain bearing-inspection-return)
  (:requirements :strips :typing)
  (:types robot bearing spot camera face)
  (:constants top bottom side1 side2 - face)
  (:predicates
    (grasps-top ?r - robot)                 ; static: gripper can grasp from the top
    (grasps-side ?r - robot)                ; static: gripper can grasp from the side
    (free ?r - robot)                       ; gripper empty
    (holding-top ?r - robot ?b - bearing)   ; held with a top grasp
    (holding-side ?r - robot ?b - bearing)  ; held with a side grasp
    (on ?b - bearing ?s - spot)             ; bearing lies on a table spot
    (clear ?s - spot)                       ; spot holds no bearing
    (presented ?b - bearing ?f - face)      ; sub-goal: face shown to an inspection camera
    (on-hi ?b - bearing)                    ; bearing lies on the human-inspection table
    (placed-hi ?b - bearing)                ; sub-goal: bearing was placed for human inspection
    (discarded ?b - bearing)                ; sub-goal: bearing discarded on the conveyor
    (home ?b - bearing ?s - spot)           ; static: the slot the bearing started on
    (returned ?b - bearing))                ; the inspected bearing was put back on its own slot

  ;; --- table spots -------------------------------------------------------------------------------
  (:action pick-top
    :parameters (?r - robot ?b - bearing ?s - spot)
    :precondition (and (grasps-top ?r) (free ?r) (on ?b ?s))
    :effect (and (holding-top ?r ?b) (clear ?s) (not (free ?r)) (not (on ?b ?s))))
  (:action pick-side
    :parameters (?r - robot ?b - bearing ?s - spot)
    :precondition (and (grasps-side ?r) (free ?r) (on ?b ?s))
    :effect (and (holding-side ?r ?b) (clear ?s) (not (free ?r)) (not (on ?b ?s))))
  (:action place-top
    :parameters (?r - robot ?b - bearing ?s - spot)
    :precondition (and (holding-top ?r ?b) (clear ?s))
    :effect (and (on ?b ?s) (free ?r) (not (clear ?s)) (not (holding-top ?r ?b))))
  (:action place-side
    :parameters (?r - robot ?b - bearing ?s - spot)
    :precondition (and (holding-side ?r ?b) (clear ?s))
    :effect (and (on ?b ?s) (free ?r) (not (clear ?s)) (not (holding-side ?r ?b))))

  ;; --- presenting a face to a camera: only with a grasp that leaves the face visible --------------
  (:action present-top                      ; top face: visible only in a side grasp
    :parameters (?r - robot ?b - bearing ?c - camera)
    :precondition (holding-side ?r ?b)
    :effect (presented ?b top))
  (:action present-bottom-top               ; bottom face: visible in a top grasp ...
    :parameters (?r - robot ?b - bearing ?c - camera)
    :precondition (holding-top ?r ?b)
    :effect (presented ?b bottom))
  (:action present-bottom-side              ; ... and in a side grasp
    :parameters (?r - robot ?b - bearing ?c - camera)
    :precondition (holding-side ?r ?b)
    :effect (presented ?b bottom))
  (:action present-side1                    ; side faces: visible only in a top grasp
    :parameters (?r - robot ?b - bearing ?c - camera)
    :precondition (holding-top ?r ?b)
    :effect (presented ?b side1))
  (:action present-side2
    :parameters (?r - robot ?b - bearing ?c - camera)
    :precondition (holding-top ?r ?b)
    :effect (presented ?b side2))

  ;; --- handover between the robots: the receiver grasps what the giver leaves free ---------------
  (:action handover-top-side
    :parameters (?g - robot ?r - robot ?b - bearing)
    :precondition (and (holding-top ?g ?b) (free ?r) (grasps-side ?r))
    :effect (and (holding-side ?r ?b) (free ?g) (not (holding-top ?g ?b)) (not (free ?r))))
  (:action handover-side-top
    :parameters (?g - robot ?r - robot ?b - bearing)
    :precondition (and (holding-side ?g ?b) (free ?r) (grasps-top ?r))
    :effect (and (holding-top ?r ?b) (free ?g) (not (holding-side ?g ?b)) (not (free ?r))))

  ;; --- human inspection: only after all four faces were presented --------------------------------
  ;; The inspection table holds any number of bearings; jaxpne.bearing.domain_text(hi_capacity_one=True)
  ;; gives the reading in which it holds one at a time (docs/bearing-domain.md).
  (:action place-hi-top
    :parameters (?r - robot ?b - bearing)
    :precondition (and (holding-top ?r ?b)
                       (presented ?b top) (presented ?b bottom) (presented ?b side1) (presented ?b side2))
    :effect (and (on-hi ?b) (placed-hi ?b) (free ?r) (not (holding-top ?r ?b))))
  (:action place-hi-side
    :parameters (?r - robot ?b - bearing)
    :precondition (and (holding-side ?r ?b)
                       (presented ?b top) (presented ?b bottom) (presented ?b side1) (presented ?b side2))
    :effect (and (on-hi ?b) (placed-hi ?b) (free ?r) (not (holding-side ?r ?b))))
  (:action pick-hi-top
    :parameters (?r - robot ?b - bearing)
    :precondition (and (grasps-top ?r) (free ?r) (on-hi ?b))
    :effect (and (holding-top ?r ?b) (not (free ?r)) (not (on-hi ?b))))
  (:action pick-hi-side
    :parameters (?r - robot ?b - bearing)
    :precondition (and (grasps-side ?r) (free ?r) (on-hi ?b))
    :effect (and (holding-side ?r ?b) (not (free ?r)) (not (on-hi ?b))))

  ;; --- back to the bearing's own slot after human inspection -------------------------------------
  (:action return-top
    :parameters (?r - robot ?b - bearing ?s - spot)
    :precondition (and (holding-top ?r ?b) (placed-hi ?b) (home ?b ?s) (clear ?s))
    :effect (and (on ?b ?s) (returned ?b) (free ?r) (not (clear ?s)) (not (holding-top ?r ?b))))
  (:action return-side
    :parameters (?r - robot ?b - bearing ?s - spot)
    :precondition (and (holding-side ?r ?b) (placed-hi ?b) (home ?b ?s) (clear ?s))
    :effect (and (on ?b ?s) (returned ?b) (free ?r) (not (clear ?s)) (not (holding-side ?r ?b))))

  ;; --- discarding on the conveyor, after human inspection ----------------------------------------
  (:action discard-top
    :parameters (?r - robot ?b - bearing)
    :precondition (and (holding-top ?r ?b) (returned ?b))
    :effect (and (discarded ?b) (free ?r) (not (holding-top ?r ?b))))
  (:action discard-side
    :parameters (?r - robot ?b - bearing)
    :precondition (and (holding-side ?r ?b) (returned ?b))
    :effect (and (discarded ?b) (free ?r) (not (holding-side ?r ?b))))
)
