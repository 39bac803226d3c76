robot: kuka-like
comment: fpjax-6dof's spheres (the links are the same); self_collision_ignore by python -m fpjax.kinematics.self_collision
  tests/robots/kuka-like.urdf --samples 20000 --seed 0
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
  - center: [0.0, 0.0, 0.06]
    radius: 0.12
  link_2:
  - center: [0.0, 0.0, 0.12]
    radius: 0.1
  - center: [0.0, 0.0, 0.35]
    radius: 0.1
  - center: [0.0, 0.0, 0.58]
    radius: 0.1
  link_3:
  - center: [0.0, 0.0, 0.0]
    radius: 0.1
  - center: [0.0, 0.0, 0.14]
    radius: 0.085
  link_4:
  - center: [0.0, 0.0, 0.05]
    radius: 0.08
  - center: [0.0, 0.0, 0.21]
    radius: 0.08
  link_5:
  - center: [0.0, 0.0, 0.0]
    radius: 0.08
  head:
  - center: [0.0, 0.0, 0.06]
    radius: 0.09
  - center: [0.0, 0.0, 0.15]
    radius: 0.065
  roller:
  - center: [0.0, -0.03, 0.0]
    radius: 0.05
  - center: [0.0, 0.0, 0.0]
    radius: 0.05
  - center: [0.0, 0.03, 0.0]
    radius: 0.05
self_collision_ignore:
  base_top: [head, link_3, link_4, link_5, roller]
  head: [link_1, link_2, link_3, link_4]
  link_1: [link_3, link_4, link_5, roller]
  link_2: [link_4, link_5, roller]
  link_3: [link_5, roller]
  link_4: [roller]
