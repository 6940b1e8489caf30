%YAML:1.0
---%YAML:1.0
---
# DJI Phantom 4 RTK (FC6310R) at 1368x912, the calibration OpenSfM bundle
-#a