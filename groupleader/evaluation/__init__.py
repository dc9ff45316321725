"""Evaluation against hand-labelled ground truth: readers, box matching, the paper's Table 2
counting (6.3), what that count hides (confusion, per-role P/R/F1, misses, MOT metrics, leader
tracking), report formats, figures, dataset manifests and the evaluate/compare runners."""
