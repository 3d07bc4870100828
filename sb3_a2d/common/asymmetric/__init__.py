"""Parts shared by algorithms whose networks see different keys of a Dict observation."""
