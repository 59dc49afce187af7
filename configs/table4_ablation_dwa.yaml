# Table 4 of the article: the DWA ablation among pedestrians. Every variant follows the improved
# A* key points; the baseline scores heading + velocity + clearance, the others add the two global
# path terms or the dynamic term on their own (SOA-DWA, all terms together, is in Table 5).
name: table4_ablation_dwa
description: "Table 4: DWA ablation (baseline, + global path terms, + dynamic term) in the dynamic unknown scenarios"
trials: 30
base_seed: 2025
profile: article  # the article's procedure (see experiments/profiles.py)
algorithms: [dwa_baseline, dwa_path_terms, dwa_dynamic_term]
reference_algorithm: dwa_baseline
scenarios:
  - s1_dynamic_unknown
  - s2_dynamic_unknown
