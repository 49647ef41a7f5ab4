# The initialiser's output (td_vio::InitialState in include/td_vio/initialization/initial_state.h),
# consumed by the estimator; published as a ConstPtr (no copy between nodelets of one manager).
# (Not named InitialState: the generated td_vio::InitialState would clash with the core struct.)
Header header            # stamp: image stamp of the newest window frame; frame_id: "world"
float64 td               # image clock + td = IMU clock [s]; frame k was taken at IMU time stamps[k] + td
float64 td_sigma         # its standard deviation [s]: the estimator's prior on the first frame's td
float64[] stamps         # image stamps of the window frames, oldest first (image clock) [s]
# Body (IMU) states at IMU time stamps[k], world frame z up, yaw of state 0 zero, metric;
# parallel arrays, 3 (or 4) values per state.
float64[] p_w_b          # x y z
float64[] v_w_b          # x y z
float64[] q_w_b          # x y z w (Hamilton, body to world)
float64[] ba             # accelerometer bias
float64[] bg             # gyroscope bias
float64[3] g_w           # gravity reaction in the world frame, (0, 0, |g|)
uint32[] landmark_ids    # triangulated landmarks by feature id
float64[] p_w_f          # x y z per landmark, world frame
float64[9] R_b_c         # camera to body rotation used, row-major
float64[3] p_b_c         # camera position in the body frame
float64 scale            # metric scale applied to the visual reconstruction
bool at_rest            # the window stood still: no landmarks yet, velocity held at zero while the images stay still
float64 bg_sigma         # standard deviation of the measured gyroscope bias [rad/s]; 0: not measured, no prior
