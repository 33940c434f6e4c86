-- A campaign's navigation settings (JSON `CampaignNavigation`: the alignment window, the
-- ride limits), set at creation or replaced by PATCH /api/v1/campaigns/{id}; '{}' is the
-- defaults. `navigation_revision` counts the changes: the re-navigation a change starts is
-- keyed by it.
ALTER TABLE campaigns ADD COLUMN navigation TEXT NOT NULL DEFAULT '{}';
ALTER TABLE campaigns ADD COLUMN navigation_revision BIGINT NOT NULL DEFAULT 0;
