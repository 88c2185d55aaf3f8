"""dmptamp: task and motion planning of pick-and-place with learned DMP shape policies.

A symbolic planner (Fast Downward through unified-planning) decides which cube goes where; a
learned shape policy maps two numbers describing the obstacles between start and goal,
(r_c, r_L), to the forcing-term weights of a Dynamic Movement Primitive, which turns every action
into a trajectory without search. Everything runs in MuJoCo (UR5e + Robotiq 2F-85).

The system follows D. Urbaniak, *Blending Task and Motion Planning using Learning from
Demonstration and Reinforcement Learning*, master's thesis, TU Munich, 2021.
"""

__version__ = "0.1.0"
