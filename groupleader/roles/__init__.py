"""Role logics: the paper's Table 1 (``paper``), its exponential-motion voting (``exponential``)
and ours (``ours``)."""
