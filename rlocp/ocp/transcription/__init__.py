"""The transcriptions: what maps the formulation's Functions over the grid into a parametrized NLP
(:mod:`~rlocp.ocp.transcription.full` for ``ocp``, :mod:`~rlocp.ocp.transcription.reduced` with
:mod:`~rlocp.ocp.transcription.kinematic` for ``ocp-reduced``), and the initial guesses on that grid
(:mod:`~rlocp.ocp.transcription.guess`)."""
