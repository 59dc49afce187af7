"""Benchmarks from outside the article, run as soadwa scenarios (see docs/guide.md).

* :mod:`.barn`: the 300 BARN worlds (Perille et al., "Benchmarking Metric Ground Navigation",
  IEEE SSRR 2020) and the ICRA BARN Challenge protocol (``run.py`` of Daffan/the-barn-challenge).
"""
