"""Experiments: config derivation, training curves and the Semi-BEVseg protocol (grid, runs, report)."""
from .config_derivation import evenly_spaced_subset, replace_data_roots, scale_ema_horizon, shorten_schedule
from .protocol import (BASELINE_METHOD, DEFAULT_METHODS, DEFAULT_RATIOS, DEFAULT_SEEDS, PROTOCOL_METHODS, RESULT_FILE,
                       RUN_RECORD, ProtocolError, ProtocolMethod, ProtocolRun, RunOverrides, build_grid, check_world,
                       config_fingerprint, execute_run, finished_runs_outside, run_config, run_state)
from .protocol_report import (control_table, markdown_report, paired_difference, paper_ablation_table,
                              plot_protocol_curves, summarize, training_table, write_protocol_outputs)
from .results_document import DOCUMENT_TABLES, check_results_document, marked_table, write_results_document_table
from .run_precision import recorded_precision, training_precision
from .training_curves import (format_summary, load_scalars, logged_keys, miou_keys, plot_curves, plot_keys,
                              scalar_files, supervised_loss, train_time_summary, unlabeled_loss_keys)

__all__ = [
    'evenly_spaced_subset', 'replace_data_roots', 'scale_ema_horizon', 'shorten_schedule', 'BASELINE_METHOD',
    'DEFAULT_METHODS', 'DEFAULT_RATIOS', 'DEFAULT_SEEDS', 'PROTOCOL_METHODS', 'RESULT_FILE', 'RUN_RECORD',
    'ProtocolError', 'ProtocolMethod', 'ProtocolRun', 'RunOverrides', 'build_grid', 'check_world', 'config_fingerprint',
    'execute_run', 'finished_runs_outside', 'run_config', 'run_state', 'control_table', 'markdown_report',
    'paired_difference', 'paper_ablation_table', 'plot_protocol_curves', 'summarize', 'training_table',
    'write_protocol_outputs', 'DOCUMENT_TABLES', 'check_results_document', 'marked_table',
    'write_results_document_table', 'recorded_precision', 'training_precision', 'format_summary', 'load_scalars',
    'logged_keys', 'miou_keys', 'plot_curves', 'plot_keys', 'scalar_files', 'supervised_loss', 'train_time_summary',
    'unlabeled_loss_keys'
]
