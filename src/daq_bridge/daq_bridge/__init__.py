"""DAQ bridge: board descriptions, channel maps, backends (sim, comedi) and the bridge node."""
