# Beyond the article: the scenarios of Table 5 (table5_soa_dwa.yaml: the same scenarios, seed,
# trials and profile) with the field's planners beside SOA-DWA (issue 24): nav2's global planners
# NavFn and Theta* where the map is all there is (static known, as A* in Table 5), and nav2's
# controllers DWB, MPPI and Regulated Pure Pursuit (each following NavFn's path) everywhere. NOT
# the article's rows: Table 5, its rows and its verdicts come from table5_soa_dwa alone. Every
# trial meets the world of the same trial of table5_soa_dwa, so soa_dwa's rows here are those of
# Table 5 and the paired tests against it pair the same worlds.
# Run it alone (`soadwa run table5_field`) or beside the article (`soadwa reproduce --field-planners`).
name: table5_field
description: "Beyond the article: Table 5's scenarios with nav2's NavFn, Theta*, DWB, MPPI and RPP beside SOA-DWA"
trials: 30
base_seed: 2025
profile: article
algorithms: [navfn, theta_star, soa_dwa, dwb, mppi, rpp]
reference_algorithm: soa_dwa
scenarios:
  - s1_static_known
  - s2_static_known
  - s1_static_unknown
  - s2_static_unknown
  - s1_dynamic_unknown
  - s2_dynamic_unknown
