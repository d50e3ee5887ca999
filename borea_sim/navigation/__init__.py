"""Navigation (paper §5): attitude filter and the EMC state predictors (23)–(26)."""
