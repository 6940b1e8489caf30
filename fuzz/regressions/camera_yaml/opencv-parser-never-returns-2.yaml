%YAML:1.0
---
#era_matrix: !!opencv-matrix
   rows: 3
   cols:세�<?세세세세세세세세세세세세세세세세세세세세17972, 0.00025952re, trix
41, -0.05163912798707162 ]
