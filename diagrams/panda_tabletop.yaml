# Franka Panda (Franka Hand, wrist RealSense D435) over a table with three household objects.
# Objects without a pose are placed at random in placement.workspace, from placement.seed.
# plant_config, simulator_config, cameras and visualization are Drake's own config structs
# (MultibodyPlantConfig, SimulatorConfig, CameraConfig, VisualizationConfig); a field left out
# keeps graspdiagram's default (graspdiagram/scenario.py).
arm: panda
objects:
  - name: small_box
    pose: {xyz: [0.50, 0.10, 0.0], rpy_deg: [0, 0, 30]}
  - name: screwdriver
  - name: mug
placement:
  seed: 7
plant_config:
  time_step: 0.002
  contact_model: hydroelastic_with_fallback
  discrete_contact_approximation: lagged
cameras:
  wrist:  # X_PB is relative to the arm's camera mount frame
    width: 640
    height: 480
    focal: !FovDegrees {y: 42}
    fps: 10
    z_near: 0.07
    z_far: 2.0
visualization:
  publish_period: 0.05
control_period: 0.01
