# Table 5 of the article: A*, traditional DWA and SOA-DWA on both maps in the three scenario kinds.
# A* cannot react to obstacles it does not know, so it runs in the static known scenarios only.
name: table5_soa_dwa
description: "Table 5: A*, DWA and SOA-DWA in static known, static unknown and dynamic unknown scenarios"
trials: 30
base_seed: 2025
# The article's procedure (profile: article); rows named *_plus are soadwa's improved method
# (profile soadwa), shown beside the article's rows, never in their place.
profile: article
algorithms: [astar, dwa, soa_dwa, soa_dwa_plus]
reference_algorithm: soa_dwa
scenarios:
  - s1_static_known
  - s2_static_known
  - s1_static_unknown
  - s2_static_unknown
  - s1_dynamic_unknown
  - s2_dynamic_unknown
