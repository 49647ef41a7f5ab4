"""td_vio evaluation: trajectory readers, ATE/RPE/td metrics on evo, plots and the benchmark sweep."""
