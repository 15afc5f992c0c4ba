"""Analysis of fpid runs: seed and sweep aggregation, robustness, the fuzzy layer's share."""
