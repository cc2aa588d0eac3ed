# The state of a whereami localiser (the MCL or the EKF node), published after every filter
# update on the node's ~status topic. See docs/mcl.md and docs/ekf.md for the definitions.
Header header
string localiser          # "mcl" or "ekf"
string state              # mcl: "uninitialised" | "converging" | "converged"; ekf: "tracking" | "lost"
bool converged            # mcl: state == "converged"; ekf: state == "tracking"
geometry_msgs/Pose2D pose # the published estimate (global frame)
float64 position_stddev   # [m] square root of the largest eigenvalue of the xy covariance
float64 yaw_stddev        # [rad]
uint32 particles          # mcl: particles in the set (0 for the ekf)
uint32 clusters           # mcl: pose hypotheses (clusters of particles)
float64 best_weight       # mcl: weight of the best cluster, in [0, 1]
uint32 injected           # mcl: random particles the last resampling added (recovery)
float64 w_slow            # mcl: long-term average likelihood per beam (augmented MCL)
float64 w_fast            # mcl: short-term average likelihood per beam
float64 nis               # ekf: normalised innovation squared of the last update
uint32 updates            # filter updates since start
uint32 skipped_scans      # scans dropped as unusable (no tf, no valid beam, ...; ekf: or not registered) since start
float64 update_time       # [s] wall time the last filter update took
