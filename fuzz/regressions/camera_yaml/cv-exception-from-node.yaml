%YAML:1.0
---
# ÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿThe paper's colour camera as the planner sees it: PAL 768x576, 50 deg horizontal field of view,
# square pixels, principal point at the centre, no distortion. f = 3%YAML:1.0
---
# ÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿ85 /ÿÿÿÿÿÿ 