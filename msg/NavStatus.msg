# The navigation node's state (move_base's replacement), on ~nav_status (~status is the
# move_base action's GoalStatusArray) after every control cycle
# in which something changed and at least once a second. See docs/nav.md.
Header header
string state              # idle | planning | controlling | recovering | succeeded | aborted
string recovery           # the running recovery: clear_costmaps | rotate | back_up | clear_all_costmaps | back_off ("" none)
string reason             # why the last goal was aborted or refused, or the current failure ("" none)
geometry_msgs/Pose2D goal # the active (or last) goal, global frame
float64 distance_to_goal  # [m] straight line, by the localiser's pose
float64 plan_length       # [m] of the current global plan (0 without one)
uint32 recoveries         # recoveries run for this goal
uint32 bumps              # contacts (bumper) on the way to this goal
float64 cycle_time        # [s] wall time of the last control cycle
