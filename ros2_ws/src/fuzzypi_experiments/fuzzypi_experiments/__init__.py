"""The paper's experiment: batch runner, and analysis of recorded bags (Table 2, Figs. 6-10)."""
