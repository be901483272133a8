# delaylab::reports is added by the reports work (OpenCV plotting, report assembly).
