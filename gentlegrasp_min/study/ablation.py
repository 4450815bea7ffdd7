"""The measured Table I under its former name: everything lives in :mod:`gentlegrasp_min.study.table1`."""

from .table1 import (MEASURED_PATH, TABLE1_KIND, Table1, load_measured, refuse_table_overwrite,  # noqa: F401
                     run_table1, train_row)

__all__ = ["Table1", "run_table1", "load_measured", "refuse_table_overwrite", "TABLE1_KIND"]
