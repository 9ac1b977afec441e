# No demonstrations (plain D4PG)
guidance: null
