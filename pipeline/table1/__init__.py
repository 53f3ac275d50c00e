"""Table 1: scoring classifiers and annotators on the test and CF splits, beside the paper's figures."""
