"""Networks, training, evaluation, inference and structure extraction (torch; no bpy).

In progress (issue 5): the completion network (`model.py`, `groups.py`) with its unrolled and
naive schedules is built and tested; training, evaluation, prediction and the default model are
not yet.
"""
