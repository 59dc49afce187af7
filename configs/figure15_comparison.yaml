# Figure 15 of the article: SOA-DWA against the two earlier A*+DWA fusions on both maps with
# unknown static obstacles and pedestrians. fusion_keynode stands for reference [24] and
# fusion_bspline for reference [25] (see the README, "Fusion stand-ins").
name: figure15_comparison
description: "Figure 15: SOA-DWA vs fusion [24] (key nodes) and fusion [25] (B-spline) with unknown obstacles and pedestrians"
trials: 30
base_seed: 2025
# The article's procedure (profile: article); rows named *_plus are soadwa's improved method
# (profile soadwa), shown beside the article's rows, never in their place.
profile: article
algorithms: [fusion_keynode, fusion_bspline, soa_dwa, soa_dwa_plus]
reference_algorithm: soa_dwa
scenarios:
  - s1_comparison
  - s2_comparison
