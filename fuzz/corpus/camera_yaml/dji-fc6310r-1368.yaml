%YAML:1.0
---
# DJI Phantom 4 RTK (FC6310R) at 1368x912, the calibration OpenSfM bundle-adjusted for the
# orthority ODM frames (../shared/data/orthority/odm/opensfm/reconstruction.json):
# f = 0.6664614123723713 * 1368 px; c = size/2 - 0.5 + c_norm * 1368 px (OpenSfM's pixel convention).
image_width: 1368
image_height: 912
camera_matrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 911.71921212540, 0., 681.38501077, 0., 911.71921212540, 462.00056463, 0., 0., 1. ]
distortion_coefficients: !!opencv-matrix
   rows: 1
   cols: 5
   dt: d
   data: [ -0.2640629100413887, 0.10188934223670705, 0.0007345906274317972, 0.0002595206713083041, -0.02581956399353581 ]
