"""From runs to evidence: intervals and paired tests (`.stats`), the rounding probe
(`.stability`), figures (`.plotting`, `.benchmark_figures`), the replication report's verdict
rules (`.claims`, `.benchmark_claims`), its local-minimum section (`.escape_report`) and number
formats (`.report_text`)."""
