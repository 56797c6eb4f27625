"""rotbeam_env: rotating nonlinear thin-walled composite beam (Piovan & Sampaio), batched."""
