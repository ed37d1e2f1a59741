"""Metrics of a closed-loop run, from its recorded series: the paper's (`run`) and how far
the plan and the plant agree (`agreement`)."""

from .agreement import (agreement_figures, agreement_table, body_agreement, compare_moments,
                        force_agreement, moment_agreement, motion_agreement, plan_moments,
                        planned_force_across_gap)
from .run import (CHUNK_ROWS, CONTACT_THRESHOLD, SLIPPAGE_DISTANCE, SLIPPAGE_GAIN, Targets,
                  contact_events, iteration_counts, object_yaw,
                  orientation_errors, pair_labels, percentiles_ms, series_metrics, slippage_sum,
                  tracking_errors)

__all__ = ["CHUNK_ROWS", "CONTACT_THRESHOLD", "SLIPPAGE_DISTANCE", "SLIPPAGE_GAIN",
           "agreement_figures", "agreement_table", "body_agreement", "compare_moments",
           "contact_events", "force_agreement", "iteration_counts", "moment_agreement",
           "motion_agreement", "object_yaw", "orientation_errors", "pair_labels",
           "percentiles_ms", "plan_moments", "planned_force_across_gap", "series_metrics",
           "slippage_sum", "Targets", "tracking_errors"]
