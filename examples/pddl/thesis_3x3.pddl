; The problem of examples/tasks/thesis_3x3.toml (domain: cube_world.pddl).
(define (problem thesis-3x3)
  (:domain cube-world)
  (:objects
    cell-0-0 cell-0-1 cell-0-2 cell-1-0 cell-1-1 cell-1-2 cell-2-0 cell-2-1 cell-2-2 - cell
    cube1 cube2 cube3 cube4 cube5 cube6 cube7 cube8 - cube)
  (:init
    (on cell-0-0 cube3)
    (on cell-0-1 cube6)
    (on cell-0-2 cube2)
    (on cell-1-0 cube4)
    (on cell-1-1 air)
    (on cell-1-2 cube8)
    (on cell-2-0 cube5)
    (on cell-2-1 cube1)
    (on cell-2-2 cube7))
  (:goal (and
    (on cell-1-1 cube1)
    (on cell-0-1 cube2)
    (on cell-2-0 cube3)
    (on cell-1-0 cube4)
    (on cell-0-0 cube5)
    (on cell-1-2 cube6)
    (on cell-2-1 cube7)
    (on cell-2-2 cube8)
    (on cell-0-2 air))))
