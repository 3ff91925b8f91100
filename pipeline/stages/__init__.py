"""One thin module per stage: load inputs, call the libraries, save outputs.

Each stage module has ``run(...)`` that reads its inputs through the artifact
models, writes its outputs through ``runfiles.staged_outputs`` and records in
``params`` the options it was run with, so that ``layup run`` can skip a stage
whose inputs and options are unchanged (see ``pipeline.stages.whole``).
"""
