# Beyond the article: goal-only DWA against key-point-guided SOA-DWA on the room-and-door map
# (scenario2_rooms), where heading for the final goal runs into wall pockets that face it. The
# success rates and outcomes show the local-minimum trap that key-point guidance avoids.
name: rooms_local_minima
description: "Beyond the article: DWA vs SOA-DWA on the room-and-door map (local minima)"
trials: 30
base_seed: 2025
# The article's procedure (profile: article); rows named *_plus are soadwa's improved method
# (profile soadwa), shown beside the article's rows, never in their place.
profile: article
algorithms: [dwa, soa_dwa, soa_dwa_plus]
reference_algorithm: soa_dwa
scenarios:
  - s2r_static_known
  - s2r_dynamic_unknown
