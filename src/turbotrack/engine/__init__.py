"""The engine: definition files and architectures (:mod:`.definition`, :mod:`.arch`,
:mod:`.elements`), sizing at the design point (:mod:`.design`), the compiled element interpreter
(:mod:`.cycle`, :mod:`.components`; compiled once behind a C symbol, :mod:`.cycle_ptr`), the
steady-state model (:mod:`.model`) and transients (:mod:`.transient`, :mod:`.tstep`,
:mod:`.tstep_ptr`, :mod:`.dynamics`)."""
