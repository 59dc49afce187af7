"""Analysis: summaries and result files, statistics, the article's numbers, figures and the reproduction."""
