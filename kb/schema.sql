-- schema.sql — the scene knowledge base of a workplace.
--
-- A scene is authored as SQL text that only INSERTs rows into these tables
-- (examples/*/scene.sql) and is loaded with `motionc kb load scene.sql -o
-- scene.db`, which creates these tables first.  This file is embedded in the
-- motionc binary: it is the one definition of the schema.
--
-- Frames and units
--   Floor-plan frame: metres; x and y on the floor, z up (right-handed).
--   Angles are degrees counter-clockwise about +z seen from above, 0 = +x:
--   facing 90 means looking along +y.
--   Object frame: origin at the centre of the bottom face of the object's
--   bounding box; x, y, z along the box's edges (size_x, size_y, size_z).
--   The pose maps the object frame into the floor-plan frame.  Grasp points,
--   surfaces and holes are given in the object frame so they move with it
--   when the object is carried; places and obstacles are fixed in the floor
--   plan.
--
-- Names
--   Plans name objects as "[the] [adjectives…] noun [identifier]": "bin 3",
--   "bolt M6", "the red box".  An object's name is what a plan writes
--   (matched case-insensitively), its type is the noun, its colour an
--   adjective.  Names, aliases and types are words of letters, digits, '-'
--   and '_' separated by single spaces (checked when a scene is loaded).

PRAGMA application_id = 1297044558;  -- 'MOTN': a motionc scene database
PRAGMA user_version = 1;             -- schema version; motionc refuses others

-- The workplace itself: exactly one row.  A plan's `scene "NAME"` header must
-- name it.  The worker starts standing at (start_x, start_y).
CREATE TABLE scene (
    id               INTEGER PRIMARY KEY CHECK (id = 1),
    name             TEXT NOT NULL CHECK (length(name) BETWEEN 1 AND 63),
    start_x          REAL NOT NULL,
    start_y          REAL NOT NULL,
    start_facing_deg REAL NOT NULL
) STRICT;

-- Everything a plan can name.  size_* are the bounding box's edges (metres,
-- object frame).  mass_kg is NULL for fixed furniture nobody lifts.
CREATE TABLE object (
    id      INTEGER PRIMARY KEY,
    name    TEXT NOT NULL UNIQUE COLLATE NOCASE CHECK (length(name) BETWEEN 1 AND 63),
    type    TEXT NOT NULL COLLATE NOCASE CHECK (length(type) BETWEEN 1 AND 63),
    colour  TEXT COLLATE NOCASE CHECK (colour IS NULL OR length(colour) BETWEEN 1 AND 63),
    size_x  REAL NOT NULL CHECK (size_x > 0),
    size_y  REAL NOT NULL CHECK (size_y > 0),
    size_z  REAL NOT NULL CHECK (size_z > 0),
    mass_kg REAL CHECK (mass_kg IS NULL OR mass_kg > 0)
) STRICT;

-- Other names a plan may use for an object ("the driver" for "screwdriver").
-- Several objects may share an alias; a plan using it is then ambiguous.
CREATE TABLE alias (
    object_id INTEGER NOT NULL REFERENCES object(id),
    alias     TEXT NOT NULL COLLATE NOCASE CHECK (length(alias) BETWEEN 1 AND 63),
    PRIMARY KEY (object_id, alias)
) STRICT;

-- Where each object is (every object has exactly one pose): the object
-- frame's origin in the floor plan, and its orientation either as a yaw about
-- +z (degrees) or as a unit quaternion (w, x, y, z) — at most one of the two;
-- neither means yaw 0.
CREATE TABLE pose (
    object_id INTEGER PRIMARY KEY REFERENCES object(id),
    x         REAL NOT NULL,
    y         REAL NOT NULL,
    z         REAL NOT NULL,
    yaw_deg   REAL,
    qw        REAL,
    qx        REAL,
    qy        REAL,
    qz        REAL,
    CHECK ((qw IS NULL) = (qx IS NULL) AND (qw IS NULL) = (qy IS NULL) AND (qw IS NULL) = (qz IS NULL)),
    CHECK (yaw_deg IS NULL OR qw IS NULL),
    CHECK (qw IS NULL OR abs(qw * qw + qx * qx + qy * qy + qz * qz - 1) < 1e-3)
) STRICT;

-- Where a hand takes hold of an object.  hand says which grip the point
-- serves: 'left' or 'right' for a one-hand grip, 'both' for a two-hand grip,
-- which has exactly two points used together (each hand takes the one on its
-- side as the worker faces the object).  (x, y, z) is the target of the hand
-- joint (the wrist) relative to the object (object frame, metres); (ax, ay,
-- az) the approach direction, the way the hand moves into the grasp (object
-- frame; (0, 0, -1) = from above).  An object without grasp points cannot be
-- picked.
CREATE TABLE grasp (
    id        INTEGER PRIMARY KEY,
    object_id INTEGER NOT NULL REFERENCES object(id),
    hand      TEXT NOT NULL CHECK (hand IN ('left', 'right', 'both')),
    x         REAL NOT NULL,
    y         REAL NOT NULL,
    z         REAL NOT NULL,
    ax        REAL NOT NULL,
    ay        REAL NOT NULL,
    az        REAL NOT NULL,
    CHECK (ax * ax + ay * ay + az * az > 1e-6)
) STRICT;

-- Where things can be put on an object: an axis-aligned rectangle of the
-- object frame centred at (cx, cy) at height z above the object's origin
-- (the tabletop, a shelf board, a bin's floor).  An object's first surface
-- (lowest id) is where "place X on OBJECT" puts things.
CREATE TABLE surface (
    id        INTEGER PRIMARY KEY,
    object_id INTEGER NOT NULL REFERENCES object(id),
    cx        REAL NOT NULL,
    cy        REAL NOT NULL,
    z         REAL NOT NULL,
    size_x    REAL NOT NULL CHECK (size_x > 0),
    size_y    REAL NOT NULL CHECK (size_y > 0)
) STRICT;

-- Holes and sockets that parts are inserted or screwed into.  (x, y, z) is
-- the hole's mouth (object frame), (dx, dy, dz) the insertion direction into
-- the material (object frame; (0, 0, -1) = straight down), depth_m how far a
-- part goes in.  kind 'thread' holes take screws; turns is how many turns
-- drive a screw home (NULL: the instruction or the runtime's default decides).
-- Holes are used in id order: each takes one part.
CREATE TABLE hole (
    id         INTEGER PRIMARY KEY,
    object_id  INTEGER NOT NULL REFERENCES object(id),
    kind       TEXT NOT NULL CHECK (kind IN ('hole', 'socket', 'thread')),
    x          REAL NOT NULL,
    y          REAL NOT NULL,
    z          REAL NOT NULL,
    dx         REAL NOT NULL,
    dy         REAL NOT NULL,
    dz         REAL NOT NULL,
    depth_m    REAL NOT NULL CHECK (depth_m > 0),
    diameter_m REAL CHECK (diameter_m IS NULL OR diameter_m > 0),
    turns      REAL CHECK (turns IS NULL OR turns > 0),
    CHECK (dx * dx + dy * dy + dz * dz > 1e-6)
) STRICT;

-- Hand tools ("screw X into Y using TOOL").  (tip_x, tip_y, tip_z) is the
-- working tip in the tool's object frame; the tool is held at its grasp point
-- and works along the line from that point to the tip.
CREATE TABLE tool (
    object_id INTEGER PRIMARY KEY REFERENCES object(id),
    tip_x     REAL NOT NULL,
    tip_y     REAL NOT NULL,
    tip_z     REAL NOT NULL
) STRICT;

-- Where the worker stands: the floor point between the feet (floor plan) and
-- the facing there.  A place either serves an object (object_id: where one
-- stands to work at it; an object may have several) or is a named spot of
-- its own ("aisle"), or both.
CREATE TABLE place (
    id         INTEGER PRIMARY KEY,
    name       TEXT UNIQUE COLLATE NOCASE CHECK (name IS NULL OR length(name) BETWEEN 1 AND 63),
    object_id  INTEGER REFERENCES object(id),
    x          REAL NOT NULL,
    y          REAL NOT NULL,
    facing_deg REAL NOT NULL,
    CHECK (name IS NOT NULL OR object_id IS NOT NULL)
) STRICT;

-- Space the worker cannot walk through: axis-aligned boxes of the floor plan
-- (metres), optionally the volume of an object.
CREATE TABLE obstacle (
    id        INTEGER PRIMARY KEY,
    name      TEXT CHECK (name IS NULL OR length(name) BETWEEN 1 AND 63),
    object_id INTEGER REFERENCES object(id),
    min_x     REAL NOT NULL,
    min_y     REAL NOT NULL,
    min_z     REAL NOT NULL,
    max_x     REAL NOT NULL,
    max_y     REAL NOT NULL,
    max_z     REAL NOT NULL,
    CHECK (name IS NOT NULL OR object_id IS NOT NULL),
    CHECK (min_x < max_x AND min_y < max_y AND min_z < max_z)
) STRICT;

CREATE INDEX alias_by_name ON alias(alias);
CREATE INDEX object_by_type ON object(type);
CREATE INDEX grasp_by_object ON grasp(object_id, hand);
CREATE INDEX surface_by_object ON surface(object_id);
CREATE INDEX hole_by_object ON hole(object_id);
CREATE INDEX place_by_object ON place(object_id);
