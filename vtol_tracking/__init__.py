"""vtol_tracking: velocity-free VTOL trajectory tracking (Abdessameud & Tayebi 2010)."""
