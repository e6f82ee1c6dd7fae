# Kinova Gen3 and fifteen household objects, some alike (screws, markers), allowed to overlap,
# as in seed 000's experiments.
arm: gen3
objects:
  - {name: screwdriver}
  - {name: spoon}
  - {name: mug}
  - {name: toy_car}
  - {name: screw_long}
  - {name: screw_short}
  - {name: marker_red}
  - {name: marker_blue}
  - {name: tape_roll}
  - {name: small_box}
  - {name: banana}
  - {name: clothes_peg}
  - {name: duck_toy}
  - {name: battery}
  - {name: wood_block}
placement:
  seed: 11
  allow_overlap: true
  workspace: {x: [0.32, 0.68], y: [-0.3, 0.3]}
