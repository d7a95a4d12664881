"""The model-gap workflow (docs/model-gap.md): compare the model with measured order phasors, find
where they disagree, name the missing physical effect, add it and show the gap shrink.

Modules: :mod:`.measurement` (the ``mountopt.measurement/1`` file), :mod:`.residuals`
(simulated channels and normalised residuals), :mod:`.localise` (where the gap is, in-situ
mount stiffness), :mod:`.candidates` and :mod:`.naming` (the effect library fit and the
verdict), :mod:`.discriminate` (the measurement that tells rivals apart), :mod:`.workflow`
(the whole run), :mod:`.report` (report.json / report.html), :mod:`.synth` (synthetic
measurements with hidden effects), :mod:`.matrix` (the test matrix) and :mod:`.cleanroom`
(the held-out clean-room set), both reported in docs/gap-validation.md.
"""
