# The per-pixel high-pass filter (Scheerlinck, Barnes, Mahony, ACCV 2018); no weights.
arch: filter
contrast: 0.2            # log-intensity jump per event
cutoff_rad_s: 5.0        # decay rate; a pixel's state halves in ln2/5 = 0.14 s without events
output_quantile: 0.99    # the quantile of |state| that maps to black and white
voxel_window_us: 50000.0 # window length step() assumes when not told one
