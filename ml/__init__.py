"""Networks, training, evaluation, inference and structure extraction (torch; no bpy)."""
