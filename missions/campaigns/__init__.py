"""Ready campaigns: one pack for several missions (python -m emodel campaign NAME).  Each file is
loaded by location, like a mission file; this file only makes the folder a package for installs."""
