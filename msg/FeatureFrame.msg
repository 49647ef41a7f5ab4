# The features td_vio's tracker found in one image. Arrays are parallel, one entry per feature.
# Passed between nodelets of one manager as a ConstPtr, without a copy.
Header header        # stamp: image stamp (image clock); frame_id: the image's frame
bool restart         # the stream jumped (gap > 1 s or time going back): tracking restarted here
uint32[] ids
float64[] x          # undistorted normalised coordinates on the z = 1 plane
float64[] y
float32[] u          # pixel coordinates
float32[] v
float64[] velocity_x # of x and y, per second
float64[] velocity_y
uint32[] track_len   # number of images the feature has been seen in (1 = new)
