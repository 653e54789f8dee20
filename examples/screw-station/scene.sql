-- A screwing and insertion station: an assembly table with a fixture holding
-- a housing (four M4 threads, a pin socket, a bearing seat), a tray of parts,
-- a tool holder with a screwdriver, a work-instruction display and a trolley
-- carrying the output bin.
-- Metres, floor plan (x east, y north, z up); angles CCW from +x (90 = north).
--
--   y               [display]
--   2 |      [======assembly table======]
--   1 |       tray   fixture   holder          [trolley]
--     |                 x                          x
--   0 +-door----aisle-------------------------------------- x
--     0         1         2         3

INSERT INTO scene (id, name, start_x, start_y, start_facing_deg) VALUES (1, 'screw station', 0.3, 0.3, 0);

INSERT INTO object (id, name, type, colour, size_x, size_y, size_z, mass_kg) VALUES
    (1, 'assembly table', 'table', 'grey', 1.4, 0.8, 0.9, NULL),
    (2, 'assembly fixture', 'fixture', 'black', 0.3, 0.25, 0.05, NULL),
    (3, 'housing', 'housing', 'grey', 0.2, 0.15, 0.08, 0.9),
    (4, 'parts tray', 'tray', 'blue', 0.4, 0.3, 0.03, 0.5),
    (5, 'bolt 1', 'bolt', 'black', 0.008, 0.008, 0.016, 0.005),
    (6, 'bolt 2', 'bolt', 'black', 0.008, 0.008, 0.016, 0.005),
    (7, 'bolt 3', 'bolt', 'black', 0.008, 0.008, 0.016, 0.005),
    (8, 'bolt 4', 'bolt', 'black', 0.008, 0.008, 0.016, 0.005),
    (9, 'pin', 'pin', 'silver', 0.006, 0.006, 0.04, 0.01),
    (10, 'bearing', 'bearing', 'silver', 0.03, 0.03, 0.01, 0.03),
    (11, 'tool holder', 'holder', 'black', 0.1, 0.25, 0.05, NULL),
    (12, 'screwdriver', 'screwdriver', 'red', 0.03, 0.2, 0.03, 0.15),
    (13, 'display', 'display', 'black', 0.5, 0.05, 0.3, NULL),
    (14, 'trolley', 'trolley', 'grey', 0.6, 0.5, 0.7, NULL),
    (15, 'output bin', 'bin', 'green', 0.4, 0.3, 0.2, 0.7);

INSERT INTO alias (object_id, alias) VALUES
    (1, 'table'),
    (3, 'gearbox housing'),
    (5, 'M4 bolt'), (6, 'M4 bolt'), (7, 'M4 bolt'), (8, 'M4 bolt'),
    (9, 'dowel pin'),
    (12, 'driver');

INSERT INTO pose (object_id, x, y, z, yaw_deg) VALUES
    (1, 1.5, 1.6, 0.0, 0),
    (2, 1.5, 1.4, 0.9, 0),
    (3, 1.5, 1.4, 0.95, 0),
    (4, 1.15, 1.35, 0.9, 0),
    (5, 1.05, 1.3, 0.905, 0),
    (6, 1.1, 1.3, 0.905, 0),
    (7, 1.15, 1.3, 0.905, 0),
    (8, 1.2, 1.3, 0.905, 0),
    (9, 1.25, 1.4, 0.905, 0),
    (10, 1.3, 1.3, 0.905, 0),
    (11, 2.0, 1.4, 0.9, 0),
    (12, 2.0, 1.4, 0.95, 0),
    (13, 1.5, 2.1, 1.2, 0),
    (14, 3.2, 1.5, 0.0, 0),
    (15, 3.2, 1.5, 0.7, 0);

INSERT INTO surface (object_id, cx, cy, z, size_x, size_y) VALUES
    (1, 0.0, 0.0, 0.9, 1.36, 0.76),
    (2, 0.0, 0.0, 0.05, 0.28, 0.22),
    (4, 0.0, 0.0, 0.005, 0.38, 0.28),
    (11, 0.0, 0.0, 0.05, 0.08, 0.24),
    (14, 0.0, 0.0, 0.7, 0.58, 0.48),
    (15, 0.0, 0.0, 0.01, 0.38, 0.28);

-- Small parts from above; the housing from above or by its sides; the
-- screwdriver by its handle (the tip points north along its y).
INSERT INTO grasp (object_id, hand, x, y, z, ax, ay, az) VALUES
    (3, 'right', 0.0, 0.0, 0.08, 0, 0, -1), (3, 'left', 0.0, 0.0, 0.08, 0, 0, -1),
    (3, 'both', -0.1, 0.0, 0.04, 1, 0, 0), (3, 'both', 0.1, 0.0, 0.04, -1, 0, 0),
    (4, 'both', -0.2, 0.0, 0.02, 1, 0, 0), (4, 'both', 0.2, 0.0, 0.02, -1, 0, 0),
    (5, 'right', 0.0, 0.0, 0.016, 0, 0, -1), (5, 'left', 0.0, 0.0, 0.016, 0, 0, -1),
    (6, 'right', 0.0, 0.0, 0.016, 0, 0, -1), (6, 'left', 0.0, 0.0, 0.016, 0, 0, -1),
    (7, 'right', 0.0, 0.0, 0.016, 0, 0, -1), (7, 'left', 0.0, 0.0, 0.016, 0, 0, -1),
    (8, 'right', 0.0, 0.0, 0.016, 0, 0, -1), (8, 'left', 0.0, 0.0, 0.016, 0, 0, -1),
    (9, 'right', 0.0, 0.0, 0.04, 0, 0, -1), (9, 'left', 0.0, 0.0, 0.04, 0, 0, -1),
    (10, 'right', 0.0, 0.0, 0.01, 0, 0, -1), (10, 'left', 0.0, 0.0, 0.01, 0, 0, -1),
    (12, 'right', 0.0, -0.05, 0.03, 0, 0, -1), (12, 'left', 0.0, -0.05, 0.03, 0, 0, -1),
    (15, 'both', -0.2, 0.0, 0.15, 1, 0, 0), (15, 'both', 0.2, 0.0, 0.15, -1, 0, 0);

-- The housing's four M4 threads, the pin socket and the bearing seat.
INSERT INTO hole (object_id, kind, x, y, z, dx, dy, dz, depth_m, diameter_m, turns) VALUES
    (3, 'thread', -0.08, -0.055, 0.08, 0, 0, -1, 0.012, 0.004, 8),
    (3, 'thread', 0.08, -0.055, 0.08, 0, 0, -1, 0.012, 0.004, 8),
    (3, 'thread', -0.08, 0.055, 0.08, 0, 0, -1, 0.012, 0.004, 8),
    (3, 'thread', 0.08, 0.055, 0.08, 0, 0, -1, 0.012, 0.004, 8),
    (3, 'socket', 0.0, 0.04, 0.08, 0, 0, -1, 0.03, 0.006, NULL),
    (3, 'hole', 0.0, -0.02, 0.08, 0, 0, -1, 0.01, 0.03, NULL);

INSERT INTO tool (object_id, tip_x, tip_y, tip_z) VALUES (12, 0.0, 0.1, 0.015);

INSERT INTO place (name, object_id, x, y, facing_deg) VALUES
    ('door', NULL, 0.3, 0.3, 0),
    ('aisle', NULL, 1.0, 0.5, 0),
    (NULL, 1, 1.5, 0.95, 90),
    (NULL, 11, 1.9, 0.95, 90),
    (NULL, 14, 3.2, 0.95, 90);

INSERT INTO obstacle (name, object_id, min_x, min_y, min_z, max_x, max_y, max_z) VALUES
    (NULL, 1, 0.8, 1.2, 0.0, 2.2, 2.0, 0.9),
    (NULL, 14, 2.9, 1.25, 0.0, 3.5, 1.75, 0.7);
