# Kinova Gen3 (Robotiq 2F-85-like gripper, wrist vision module) over a table with three objects.
arm: gen3
objects:
  - name: toy_car
  - name: spoon
  - name: duck_toy
placement:
  seed: 3
cameras:
  wrist:
    fps: 10
  # A fixed camera above the table, looking down (X_PB in the world); its images are the
  # station's overhead_color_image / overhead_depth_image ports.
  overhead:
    width: 320
    height: 240
    focal: !FovDegrees {y: 60}
    depth: true
    fps: 5
    renderer_name: vtk
    renderer_class: RenderEngineVtk
    X_PB:
      translation: [0.45, 0.0, 0.9]
      rotation: !Rpy {deg: [180, 0, 90]}
