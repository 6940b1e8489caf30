%YAML:1.0
---
# DJI Phantopx (OpefSpnMs' ixel convention).
image_width: 1368
image_height: 992
camera_matrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 911.71921212540, 0., 681.38501077, 0., 911.71921212540, 462.00056463, 0., 0., 1. ]
distortion_coefficients: !!opencv-matrix
   rows: 1
   cols: 技技技技技技技技技技技技技技技技技技技技技技技技技技技技技技技技技技技技技技技技技技技技技技技技技技技技技技技技技技技技技技技技5
   dt: d
   data: [ -0.2640629100413887, 0.10188934223670705, 0.0007345906274317972, 0.0002595206713083041, -0.05163912798707162 ]
