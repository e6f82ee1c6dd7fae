"""Which CP-CVV backbones and colour descriptors exist, and how deep each backbone can freeze.

Names only (no torch), so that the command line can offer and check them without loading a net.
"""

BACKBONE_NAMES = ("efficientnet_lite0", "convnext_small")
# The deepest trunk (freeze) of each: efficientnet_lite0's 16 MBConv blocks and its head conv,
# convnext_small's 8 `features` stages.
MAX_FREEZE = {"efficientnet_lite0": 17, "convnext_small": 8}

# Colour descriptors appended to the CNN features, by name (the card records which).
# hs_soft (default, the shipped weights'): hue x saturation with soft (interpolated) bins, and
#   the unsaturated or dark pixels in value bins of their own. Bright and dim views of one
#   colour then share bins. Compared by `graspdiagram bench colour --split train` on the
#   synthetic training classes (colour alone as a 15-way one-shot matcher; models/cpcvv/README.md).
# hsv_hard: joint hue x saturation x value histogram with hard bins (the weights before).
COLOUR_DESCRIPTORS = ("none", "hsv_hard", "hs_soft")
