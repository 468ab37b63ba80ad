"""Analysis of run results: metrics, and later the wide-open-throttle test and comparisons."""
