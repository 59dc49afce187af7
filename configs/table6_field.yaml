# Beyond the article: the scenario of Table 6 (table6_lab.yaml: the same lab map, seed, trials and
# profile) with nav2's controllers DWB, MPPI and Regulated Pure Pursuit (each following NavFn's
# path) beside SOA-DWA (issue 24). NOT the article's rows: Table 6, its rows and its verdicts come
# from table6_lab alone. Every trial meets the world of the same trial of table6_lab, so soa_dwa's
# rows here are those of Table 6 and the paired tests against it pair the same worlds.
# Run it alone (`soadwa run table6_field`) or beside the article (`soadwa reproduce --field-planners`).
name: table6_field
description: "Beyond the article: Table 6's lab map with nav2's DWB, MPPI and RPP beside SOA-DWA"
trials: 30
base_seed: 2025
profile: article
algorithms: [soa_dwa, dwb, mppi, rpp]
reference_algorithm: soa_dwa
scenarios:
  - lab
