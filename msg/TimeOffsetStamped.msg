# td_vio's camera-IMU time offset of one frame (rqt_plot: /vins_estimator/td/td).
Header header      # stamp: the image stamp t_k (image clock); frame_id: "world"
float64 td         # td_k [s]: image clock + td = IMU clock; the image was taken at IMU time t_k + td_k
float64 td_sigma   # 1-sigma of the random walk per second, sigma_o [s/sqrt(s)] (the model, not a posterior)
