"""The capture OCP's formulation: the problem's constants and parameter layouts
(:mod:`~rlocp.ocp.formulation.formulation`) and the named SX Functions built from them
(:mod:`~rlocp.ocp.formulation.functions`)."""
