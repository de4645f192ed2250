"""The closed loop (`.simulate`: plant + controller + stop rules -> trajectory and status),
per-run metrics (`.metrics`) and the guidance field's flow lines (`.flowline`)."""
