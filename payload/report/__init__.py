"""What the toolkit shows of an arm or a run: :mod:`.describe` (``--describe``),
:mod:`.load_diagram` (the capacity against the payload's offset, ``max-payload diagram``) and
:mod:`.time_plots` (a run's q, q̇, τ, θ̂ against time). The maps' figures are in
:mod:`payload.maps.figures`."""
