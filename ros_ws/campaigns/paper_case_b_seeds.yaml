# The paper's case B (Sec. IV-B, Fig. 5: "the errors remain bounded ... the propeller speeds
# do not saturate") over 100 sensor-noise seeds, with the paper's law and the momentum-aware
# LQR law on the paper's printed gyroscopic term. Both laws see the same 100 seeds (grid cells
# share the draws). Read the landing error's median and 95th percentile per law.
name: paper_case_b_seeds
description: the paper's case B over 100 noise seeds, paper law and momentum law
base: paper_case_b
seed: 2
samples: 100
set:
  # the momentum law's design model follows the plant (the paper's printed term here)
  controller.momentum.gyroscopic_setting: paper
vary:
  seed: {integers: [0, 2147483647]}
grid:
  controller.emergency_law: [paper, momentum]
