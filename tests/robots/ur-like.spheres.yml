robot: ur-like
comment: spheres in link frames (m), by hand along each link; self_collision_ignore by python -m fpjax.kinematics.self_collision
  tests/robots/ur-like.urdf --samples 20000 --seed 0
collision_spheres:
  base_top:
  - center: [0.1, 0.1, -0.15]
    radius: 0.15
  - center: [0.1, -0.1, -0.15]
    radius: 0.15
  - center: [-0.1, 0.1, -0.15]
    radius: 0.15
  - center: [-0.1, -0.1, -0.15]
    radius: 0.15
  link_1:
  - center: [0.0, 0.0, -0.04]
    radius: 0.1
  link_2:
  - center: [0.0, 0.0, 0.12]
    radius: 0.08
  - center: [0.0, 0.0, 0.35]
    radius: 0.08
  - center: [0.0, 0.0, 0.58]
    radius: 0.08
  link_3:
  - center: [0.0, 0.0, 0.05]
    radius: 0.07
  - center: [0.0, 0.0, 0.3]
    radius: 0.065
  - center: [0.0, 0.0, 0.52]
    radius: 0.065
  link_4:
  - center: [0.0, 0.05, 0.0]
    radius: 0.06
  link_5:
  - center: [0.0, 0.0, 0.05]
    radius: 0.06
  head:
  - center: [0.0, 0.0, 0.06]
    radius: 0.07
  - center: [0.0, 0.0, 0.15]
    radius: 0.06
  roller:
  - center: [0.0, -0.03, 0.0]
    radius: 0.05
  - center: [0.0, 0.0, 0.0]
    radius: 0.05
  - center: [0.0, 0.03, 0.0]
    radius: 0.05
self_collision_ignore:
  link_1: [link_3, link_4, link_5]
  link_2: [link_4, link_5]
  link_4: [roller]
