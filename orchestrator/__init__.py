"""The orchestrator: graphs, masters, run files, the case protocol, trim, results, SSP, CLI.

Coupling graphs (graph.py), Jacobi masters over FMUs and in process (master.py), run files
(runfile.py), the case protocol in named phases (protocol.py), the rotor-alone trim through the
master (trim.py), recording (recording.py), results (results.py), the inflow validation
(validation.py), SSP 1.0 export for libcosim (ssp.py), and the sub-commands run, export-ssp
and demo. See docs/orchestrator.md."""
