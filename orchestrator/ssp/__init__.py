"""SSP 1.0 packages of a co-simulation system: written, read and checked.

An SSP package (``.ssp``) is a zip with ``SystemStructure.ssd`` at its root: the system
(components, their connectors, the connections, a default experiment) as XML, and
here the FMUs under ``resources/`` and the parameter values in
``resources/parameters.ssv``. Any SSP tool can load it.

- :mod:`.layout`: the names, namespaces and schemas of a package, its error and what a
  read finds (:class:`~.layout.SspPackage`);
- :mod:`.write`: :func:`~.write.write_ssp`;
- :mod:`.read`: :func:`~.read.read_ssp_checked`.

Running a package in other engines (fmpy's SSP simulator, Ecos) is
:mod:`orchestrator.engines`. Nothing here knows what the FMUs model: any FMI 2.0
co-simulation FMUs work.

Parameters in the package
-------------------------
The values are written once, from the ``parameters`` argument, in two places of
the package, because the two engines read different (both standard) places:

- ``resources/parameters.ssv``, a parameter set named ``parameters`` with
  hierarchical names (``plant.m_patient``), bound at the level of the System
  (``<ssd:System><ssd:ParameterBindings><ssd:ParameterBinding source=...>``);
- the same values per component, inline (``<ssd:Component><ssd:ParameterBindings>
  <ssd:ParameterBinding><ssd:ParameterValues><ssv:ParameterSet name="parameters">``)
  with bare names (``m_patient``): Ecos 0.7.2 reads parameter bindings only on
  components, and applies them only when the set is named (``--parameterSet
  parameters`` on its CLI, ``init(parameter_set="parameters")`` in Python).

:func:`read_ssp_checked` reports it when the two disagree.


Master algorithm
----------------
SSP 1.0 has no place for the master algorithm. The package records the intended one
(``jacobi`` or ``gauss-seidel``) and the communication step in an annotation of the
DefaultExperiment (type ``org.liftfmu.orchestrator.master``), for the orchestrator.
Other engines ignore it (see :mod:`orchestrator.engines`).
"""
