"""The part: polygon validation and centre of mass, the Fig. 6 edge table, the fixture
designer's constraints (keep-out zones, datum edges, fixed locators), and seeded samples."""
