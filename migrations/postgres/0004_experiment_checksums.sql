-- Issue 30 item 6: the SHA-256 of each stored log's original bytes (hex), written with
-- the file and checked when the file is served, so a damaged chunk is reported, not
-- served. NULL for logs stored before: they are served unchecked.
ALTER TABLE experiments ADD COLUMN sha256 TEXT;
