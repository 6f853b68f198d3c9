"""Controllers: the paper's laws and the baselines, behind small interfaces."""
