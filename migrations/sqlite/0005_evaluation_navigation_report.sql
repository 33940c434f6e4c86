-- An evaluation with a navigation's heading changes keeps the navigation's part of its
-- report (JSON `EvaluationNavigationReport`: the ZUPT test of every stop, the rides, the
-- position transfer head → foot); NULL for other heading sources and for evaluations
-- recorded before this column.
ALTER TABLE evaluations ADD COLUMN navigation_report TEXT;
