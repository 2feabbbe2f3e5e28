format: sniffpath.layout/1
name: 'paper validation case 1: two horizontal pipes and a union'
units: mm
strategy: nearest
mounting_surfaces:
- id: support_plate
  point: [0.0, 0.0, 0.0]
  normal: [0.0, 0.0, 1.0]
components:
- id: pipe_left
  type: pipe
  outer_diameter: 6.35
  axis:
  - [-222.6, 0.0, 50.0]
  - [-22.6, 0.0, 50.0]
- id: union
  type: fitting
  fitting_type: HyLok CUA-4-STEL
  pose:
    position: [0.0, 0.0, 50.0]
    axis: [1.0, 0.0, 0.0]
    roll_deg: 0.0
  attributes:
    mode: straight
    access_direction: [0.0, 0.0, 1.0]
- id: pipe_right
  type: pipe
  outer_diameter: 6.35
  axis:
  - [22.6, 0.0, 50.0]
  - [222.6, 0.0, 50.0]
