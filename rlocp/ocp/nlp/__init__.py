"""The NLP machinery below the transcriptions: the parametrized template and its process cache
(:mod:`~rlocp.ocp.nlp.template`), how a transcription assembles it (:mod:`~rlocp.ocp.nlp.assembly`),
stage-wise derivatives (:mod:`~rlocp.ocp.nlp.stagewise`), the compiled-library cache
(:mod:`~rlocp.ocp.nlp.compiled`), the Ipopt call (:mod:`~rlocp.ocp.nlp.solve`) and its progress lines
(:mod:`~rlocp.ocp.nlp.progress`)."""
