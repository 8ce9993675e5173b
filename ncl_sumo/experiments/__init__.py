"""The paper's evaluation as commands (SPEC §8): case definitions, parallel resumable sweeps,
results tables, figures and the findings report. Entry point: :func:`ncl_sumo.experiments.cli.main`."""
