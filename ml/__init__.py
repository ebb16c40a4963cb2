"""Networks, training, evaluation, inference and structure extraction (torch; no bpy).

In progress (issue 5): the completion network (`model.py`, `groups.py`) with its unrolled and
naive schedules, training (`train.py`), evaluation (`evaluate.py`, `metrics.py`) and prediction
(`predict.py`) are built and tested; ablations and the default model are not yet (docs/model.md).
"""
