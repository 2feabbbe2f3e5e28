format: sniffpath.layout/1
name: 'paper validation case 2: pipe-bend demonstrator'
units: mm
strategy: nearest
mounting_surfaces:
- id: support_plate
  point: [0.0, 0.0, 0.0]
  normal: [0.0, 0.0, 1.0]
components:
- id: pipe_in
  type: pipe
  outer_diameter: 6.35
  axis:
  - [-300.0, 0.0, 100.0]
  - [-22.6, 0.0, 100.0]
- id: union_low
  type: fitting
  fitting_type: HyLok CUA-4-STEL
  pose:
    position: [0.0, 0.0, 100.0]
    axis: [1.0, 0.0, 0.0]
    roll_deg: 0.0
  attributes:
    mode: plunging
    access_direction: [0.0, 0.0, 1.0]
- id: pipe_bend
  type: pipe
  outer_diameter: 6.35
  axis:
  - [22.6, 0.0, 100.0]
  - [200.0, 0.0, 100.0]
  - [200.0, 0.0, 400.0]
  - [400.0, 0.0, 400.0]
  bend_radius: 30.0
- id: union_high
  type: fitting
  fitting_type: HyLok CUA-4-STEL
  pose:
    position: [422.6, 0.0, 400.0]
    axis: [1.0, 0.0, 0.0]
    roll_deg: 0.0
  attributes:
    mode: straight
    access_direction: [0.0, 0.0, 1.0]
- id: pipe_out
  type: pipe
  outer_diameter: 6.35
  axis:
  - [445.2, 0.0, 400.0]
  - [700.0, 0.0, 400.0]
