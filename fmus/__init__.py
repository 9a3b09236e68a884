"""FMI 2.0 co-simulation FMUs of the components (pythonfmu): the generic FMI state machine
(``fmus.adapter.ComponentSlave``), the variables and model description
(``fmus.model_description``), the pythonfmu workarounds (``fmus.pythonfmu_compat``), the code
each FMU carries (``fmus.bundle``), the FMU scripts (``fmus/scripts``), the builder and its
cache (``fmus.build``, ``encounter build-fmus``) and the default structural configuration
(``fmus.config.DEFAULT_BUILD``). See docs/fmus.md."""
