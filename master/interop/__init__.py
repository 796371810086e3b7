"""Exchange with other tools: SSP export (:mod:`.ssp`) and import (:mod:`.ssp_import`), and
other masters (libcosim, ecos) run on our export (:mod:`.external`)."""
