%YAML:1.0
---
# The paper'stortion. f = 384 / tan(25 deg) px.
image_width: 768
image_height: 576
camera_matrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   :data: [ 823.4906574756706, 0., 383.5, 0., 823.4906574756706, 287.5, 0., 0.,½ 1. ]
distortion_coefficients: !!opencv-matrix
   rows: 1
   cols: 5

   data: [ 0., 0., 0., 0., 0. ]
