"""Pipeline stage: case study, simulation, recording, batch and the command line."""
