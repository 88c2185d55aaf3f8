; Four blocks from the table to one tower; the shortest plan has 6 actions.
(define (problem tower4) (:domain blocks)
  (:objects a b c d - block)
  (:init (clear a) (clear b) (clear c) (clear d) (ontable a) (ontable b) (ontable c)
         (ontable d) (handempty))
  (:goal (and (on d c) (on c b) (on b a))))
