"""The ``jaxpne`` command line: one module per sub-command family; ``main`` builds the parser and maps errors to exit codes."""
