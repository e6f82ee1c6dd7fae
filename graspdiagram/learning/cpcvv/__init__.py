"""CP-CVV (Class Partitioning and Cross Validation Voting): k Siamese nets trained on disjoint
validation slots of the training classes, combined by soft or hard voting (seed 000, Sec. III-B)."""
