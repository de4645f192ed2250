"""From runs to evidence: intervals and paired tests (`.stats`) and figures (`.plotting`)."""
