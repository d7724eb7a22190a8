//! Neural predictors on candle (CPU): the VRNN front end, CTSDG and ERM.
