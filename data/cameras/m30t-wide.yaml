%YAML:1.0
---
# A DJI Matrice 30T-like wide camera at 4K video (nominal figures, not a calibration).
# 3840x2160, 84 deg diagonal (76.2 deg horizontal), square pixels, principal point at the
# centre, no distortion: f = 2202.91 / tan(42 deg) px.
image_width: 3840
image_height: 2160
camera_matrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 2446.576272100362, 0., 1919.5, 0., 2446.576272100362, 1079.5, 0., 0., 1. ]
distortion_coefficients: !!opencv-matrix
   rows: 1
   cols: 5
   dt: d
   data: [ 0., 0., 0., 0., 0. ]
