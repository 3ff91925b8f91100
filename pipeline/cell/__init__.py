"""The robot cell: cell files and the gripper library (model), robot kinematics (robot), the mold
placed in the cell (mold), gripper rules (grippers), the gripper assignment (assign, over a ply's
flat pattern and form in form, grip layouts in candidates, poses and reach in poses), the carry
spacing of a team (spacing) and the robots' timed action motions shared by planning and
simulation (motion)."""
