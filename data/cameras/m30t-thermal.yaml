%YAML:1.0
---
# A DJI Matrice 30T-like thermal camera (nominal figures, not a calibration).
# 640x512, 61 deg diagonal (49.4 deg horizontal), square pixels, principal point at the
# centre, no distortion: f = 409.80 / tan(30.5 deg) px.
image_width: 640
image_height: 512
camera_matrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 695.7022634465751, 0., 319.5, 0., 695.7022634465751, 255.5, 0., 0., 1. ]
distortion_coefficients: !!opencv-matrix
   rows: 1
   cols: 5
   dt: d
   data: [ 0., 0., 0., 0., 0. ]
