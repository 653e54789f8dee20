-- A pick-and-place cell: a rack of three shelves holding parts bins, a
-- workbench with two fixtures, a pallet with a heavy box and a conveyor.
-- Metres, floor plan (x east, y north, z up); angles CCW from +x (90 = north).
--
--   y
--   4 |                  [=====rack=====]      |conv|
--   3 |                   bin1 bin2 bin3         |eyor|
--   2 | [===workbench===]                        |    |
--   1 |                aisle         [==pallet==]
--   0 +-entrance------------------------------------- x
--     0         1         2         3         4         5

INSERT INTO scene (id, name, start_x, start_y, start_facing_deg) VALUES (1, 'pick-place cell', 0.6, 0.6, 90);

-- Furniture (no mass: nobody lifts it).
INSERT INTO object (id, name, type, colour, size_x, size_y, size_z, mass_kg) VALUES
    (1, 'workbench', 'workbench', 'grey', 1.6, 0.8, 0.9, NULL),
    (2, 'rack', 'rack', 'blue', 1.2, 0.4, 1.8, NULL),
    (3, 'bottom shelf', 'shelf', NULL, 1.2, 0.4, 0.02, NULL),
    (4, 'middle shelf', 'shelf', NULL, 1.2, 0.4, 0.02, NULL),
    (5, 'top shelf', 'shelf', NULL, 1.2, 0.4, 0.02, NULL),
    (12, 'fixture A', 'fixture', 'black', 0.3, 0.2, 0.06, NULL),
    (13, 'fixture B', 'fixture', 'black', 0.3, 0.2, 0.06, NULL),
    (16, 'pallet', 'pallet', NULL, 1.2, 0.8, 0.15, NULL),
    (17, 'conveyor', 'conveyor', 'grey', 2.0, 0.5, 0.85, NULL),
    (18, 'monitor', 'monitor', 'black', 0.5, 0.05, 0.35, NULL);

-- Things that move.
INSERT INTO object (id, name, type, colour, size_x, size_y, size_z, mass_kg) VALUES
    (6, 'bin 1', 'bin', 'blue', 0.3, 0.4, 0.15, 0.6),
    (7, 'bin 2', 'bin', 'blue', 0.3, 0.4, 0.15, 0.6),
    (8, 'bin 3', 'bin', 'red', 0.3, 0.4, 0.15, 0.6),
    (9, 'bolt M6', 'bolt', 'silver', 0.012, 0.012, 0.03, 0.01),
    (10, 'bolt M8', 'bolt', 'silver', 0.016, 0.016, 0.04, 0.02),
    (11, 'bracket', 'bracket', 'grey', 0.08, 0.05, 0.04, 0.12),
    (14, 'box 1', 'box', 'red', 0.25, 0.2, 0.15, 1.5),
    (15, 'box 2', 'box', 'red', 0.5, 0.35, 0.3, 6.0);

INSERT INTO alias (object_id, alias) VALUES
    (1, 'bench'),
    (9, 'M6 bolt'),
    (10, 'M8 bolt'),
    (17, 'belt');

INSERT INTO pose (object_id, x, y, z, yaw_deg) VALUES
    (1, 1.0, 2.2, 0.0, 0),
    (2, 3.4, 3.6, 0.0, 0),
    (3, 3.4, 3.6, 0.28, 0),
    (4, 3.4, 3.6, 0.88, 0),
    (5, 3.4, 3.6, 1.28, 0),
    (6, 3.0, 3.6, 0.90, 0),
    (7, 3.4, 3.6, 0.90, 0),
    (8, 3.8, 3.6, 0.90, 0),
    (9, 3.0, 3.6, 0.91, 0),
    (10, 3.4, 3.6, 0.91, 0),
    (11, 3.8, 3.6, 0.91, 0),
    (12, 0.7, 2.0, 0.90, 0),
    (13, 1.3, 2.0, 0.90, 0),
    (14, 3.4, 3.55, 1.30, 0),
    (15, 4.6, 1.2, 0.15, 0),
    (16, 4.6, 1.0, 0.0, 0),
    (17, 5.25, 3.0, 0.0, 90),
    (18, 1.0, 2.5, 0.90, 0);

-- Boards, tops and bin floors things are put on (object frame).
INSERT INTO surface (object_id, cx, cy, z, size_x, size_y) VALUES
    (1, 0.0, 0.0, 0.90, 1.5, 0.7),
    (3, 0.0, 0.0, 0.02, 1.16, 0.38),
    (4, 0.0, 0.0, 0.02, 1.16, 0.38),
    (5, 0.0, 0.0, 0.02, 1.16, 0.38),
    (6, 0.0, 0.0, 0.01, 0.26, 0.36),
    (7, 0.0, 0.0, 0.01, 0.26, 0.36),
    (8, 0.0, 0.0, 0.01, 0.26, 0.36),
    (12, 0.0, 0.0, 0.06, 0.12, 0.08),
    (13, 0.0, 0.0, 0.06, 0.12, 0.08),
    (16, 0.0, 0.0, 0.15, 1.2, 0.8),
    (17, 0.0, 0.0, 0.85, 1.9, 0.4);

-- Grasp points: bins by the front lip with one hand or by the side
-- handles with both; small parts from above; boxes by the top edge or the
-- sides.
INSERT INTO grasp (object_id, hand, x, y, z, ax, ay, az) VALUES
    (6, 'right', 0.0, -0.2, 0.15, 0, 1, -1), (6, 'left', 0.0, -0.2, 0.15, 0, 1, -1),
    (6, 'both', -0.15, 0.0, 0.13, 1, 0, 0), (6, 'both', 0.15, 0.0, 0.13, -1, 0, 0),
    (7, 'right', 0.0, -0.2, 0.15, 0, 1, -1), (7, 'left', 0.0, -0.2, 0.15, 0, 1, -1),
    (7, 'both', -0.15, 0.0, 0.13, 1, 0, 0), (7, 'both', 0.15, 0.0, 0.13, -1, 0, 0),
    (8, 'right', 0.0, -0.2, 0.15, 0, 1, -1), (8, 'left', 0.0, -0.2, 0.15, 0, 1, -1),
    (8, 'both', -0.15, 0.0, 0.13, 1, 0, 0), (8, 'both', 0.15, 0.0, 0.13, -1, 0, 0),
    (9, 'right', 0.0, 0.0, 0.03, 0, 0, -1), (9, 'left', 0.0, 0.0, 0.03, 0, 0, -1),
    (10, 'right', 0.0, 0.0, 0.04, 0, 0, -1), (10, 'left', 0.0, 0.0, 0.04, 0, 0, -1),
    (11, 'right', 0.0, 0.0, 0.04, 0, 0, -1), (11, 'left', 0.0, 0.0, 0.04, 0, 0, -1),
    (14, 'right', 0.0, -0.1, 0.15, 0, 1, -1), (14, 'left', 0.0, -0.1, 0.15, 0, 1, -1),
    (14, 'both', -0.125, 0.0, 0.1, 1, 0, 0), (14, 'both', 0.125, 0.0, 0.1, -1, 0, 0),
    (15, 'right', 0.0, 0.0, 0.3, 0, 0, -1), (15, 'left', 0.0, 0.0, 0.3, 0, 0, -1),
    (15, 'both', -0.25, 0.0, 0.2, 1, 0, 0), (15, 'both', 0.25, 0.0, 0.2, -1, 0, 0);

-- Where the worker stands.
INSERT INTO place (name, object_id, x, y, facing_deg) VALUES
    ('entrance', NULL, 0.6, 0.6, 90),
    ('aisle', NULL, 2.4, 1.2, 0),
    (NULL, 1, 1.0, 1.5, 90),
    (NULL, 2, 3.4, 3.1, 90),
    (NULL, 3, 3.4, 3.1, 90),
    (NULL, 4, 3.4, 3.1, 90),
    (NULL, 5, 3.4, 3.1, 90),
    (NULL, 6, 3.0, 3.1, 90),
    (NULL, 7, 3.4, 3.1, 90),
    (NULL, 8, 3.8, 3.1, 90),
    (NULL, 16, 4.6, 1.6, -90),
    (NULL, 17, 4.75, 3.0, 0);

INSERT INTO obstacle (name, object_id, min_x, min_y, min_z, max_x, max_y, max_z) VALUES
    (NULL, 1, 0.2, 1.8, 0.0, 1.8, 2.6, 0.9),
    (NULL, 2, 2.8, 3.4, 0.0, 4.0, 3.8, 1.8),
    (NULL, 16, 4.0, 0.6, 0.0, 5.2, 1.4, 0.15),
    (NULL, 17, 5.0, 2.0, 0.0, 5.5, 4.0, 0.85);

-- Fixture A locates the M6 bolt in a socket; fixture B takes the M8 bolt in
-- a threaded hole.
INSERT INTO hole (object_id, kind, x, y, z, dx, dy, dz, depth_m, diameter_m, turns) VALUES
    (12, 'socket', 0.09, 0.0, 0.06, 0, 0, -1, 0.02, 0.006, NULL),
    (13, 'thread', 0.09, 0.0, 0.06, 0, 0, -1, 0.02, 0.008, 6);
