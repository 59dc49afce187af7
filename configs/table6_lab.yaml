# Table 6 of the article (its real-robot test), here in simulation: SOA-DWA against the two
# fusion stand-ins in a lab-like map with unknown obstacles and pedestrians.
name: table6_lab
description: "Table 6: SOA-DWA vs the fusion stand-ins in a lab-like indoor map (simulated)"
trials: 30
base_seed: 2025
# The article's procedure (profile: article); rows named *_plus are soadwa's improved method
# (profile soadwa), shown beside the article's rows, never in their place.
profile: article
algorithms: [fusion_keynode, fusion_bspline, soa_dwa, soa_dwa_plus]
reference_algorithm: soa_dwa
scenarios:
  - lab
