"""pipeline: the command line (``headforge``) and the orchestration of a build.

    cli              the typer app; commands_build (fit, build, batch, demo), commands_model (show),
                     commands_play (pose, animate, sheet), commands_eval (evaluate),
                     commands_synth (synth)
    build            build_subject: manifest -> fit -> register -> synthesize -> write -> report
    build_fit        the neutral fit of a subject (fit_neutral) and its files
    batch            many subjects on Dask
    evaluate         a fitted model against a synthetic subject's truth
    report           report.html; model_dir: reading a model folder back; output_check: outputs
    player, script, script_stream, pose_values, sheet_ranges, demo   playing FAP streams

Add a command as a ``commands_*.py`` module with its typer functions and one line in cli.py's
list.  pipeline imports every other package; nothing imports pipeline.
"""

__all__ = ["cli", "build", "build_fit", "batch", "evaluate", "report", "model_dir", "output_check", "player",
           "script", "script_stream", "pose_values", "sheet_ranges", "demo"]
