"""The live view (``--live``): a Foxglove WebSocket server in the analysis
process. :mod:`.core` builds the messages (pure), :mod:`.server` serves them
with foxglove-sdk."""
