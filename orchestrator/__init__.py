"""The orchestrator: coupling graphs (graph.py), Jacobi masters over FMUs and in process
(master.py), trim (trim.py), run files (runfile.py), the case protocol in named phases
(protocol.py), recording (recording.py) and results (results.py), SSP 1.0 export for libcosim
(ssp.py), and the sub-commands run, export-ssp and demo. See docs/orchestrator.md."""
