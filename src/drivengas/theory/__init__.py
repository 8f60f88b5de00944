"""Mode-coupling theory of the randomly driven inelastic hard-disk gas."""
