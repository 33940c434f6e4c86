-- A stored navigation that does not read back (written by an older version that let NaN
-- through as null, or damaged) is taken out of the cache: its cache_key gets a suffix so
-- the recording navigates again under the real key, and `unreadable` says why. It stays
-- for the evaluations that name it, and is never a campaign's default heading input.
ALTER TABLE navigations ADD COLUMN unreadable TEXT;
